"""`controller`: boundary signals in, thrust command out, with riser_core's controllers.

Collects the three sensor topics of one sample (matched exactly by stamp), runs the selected controller
(`control.controller`, the same names as `riser-sim`; backward differences, adaptive laws and the backlash
inverse are riser_core's), and publishes the command gamma stamped with the sample time. A sample seen
again (the plant re-sends after a timeout) is answered with the same command, not recomputed.

Checkpoint (hil.checkpoint = a path): the controller state (riser_core.checkpoint) is written atomically at
every output period; with hil.resume = true a restarted controller starts from it (its estimates exactly),
and answers only samples newer than the checkpoint. Health on /diagnostics (riser_msgs_py.diagnostics).
"""
from __future__ import annotations

import time
from pathlib import Path


from geometry_msgs.msg import PointStamped, Vector3Stamped, WrenchStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile

from sensor_msgs.msg import JointState

from riser_core import checkpoint
from riser_core.controllers import Controller
from riser_core.errors import ConfigError
from riser_core.layouts import CONTROLLER_SIGNALS
from riser_core.simulation import steps_in
from riser_msgs_py import contract as c
from riser_msgs_py import convert as cv
from riser_msgs_py import diagnostics as dg
from riser_msgs_py import monitoring as mon
from riser_msgs_py.node_utils import load_params, refuse_runtime_changes, run_node, startup, warm_up


class ControllerNode(Node):
    def __init__(self, node_name: str = "controller", **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        with startup(self):
            params = load_params(self, "controller parameters")
            dt = float(params["grid.dt"])
            n_ctrl = steps_in(float(params["control.period"]), dt, "control.period")
            self.period_ns = cv.seconds_to_ns(n_ctrl * dt)
            self.controller = Controller(params["control.controller"], params, n_ctrl * dt)
            warm_up(self.controller)
            n_out = steps_in(float(params["output.period"]), dt, "output.period")
            self.out_every_ns = cv.seconds_to_ns(n_out * dt)
            duration = float(params["hil.duration"])
            self.last_sample_ns = cv.seconds_to_ns(duration) - self.period_ns if duration > 0 else -1
            self.checkpoint_path = str(params["hil.checkpoint"])
            self.resumed: checkpoint.Checkpoint | None = None
            if self.checkpoint_path and not Path(self.checkpoint_path).parent.is_dir():
                raise ConfigError(f"hil.checkpoint: the folder of {self.checkpoint_path} does not exist")
            if params["hil.resume"]:
                if not self.checkpoint_path:
                    raise ConfigError("hil.resume is true but hil.checkpoint (the checkpoint file) is not set")
                self.resumed = checkpoint.restore(self.checkpoint_path, self.controller)
            realtime = params["hil.mode"] == "realtime"
            self.expected_hz = float(params["hil.real_time_factor"]) / (n_ctrl * dt) if realtime else 0.0
        refuse_runtime_changes(self)
        self.pending: dict[int, list] = {}  # stamp -> [p(w), p'(w), p'''(w)] as they arrive
        self.last_ns = -1 if self.resumed is None else self.resumed.stamp_ns
        self.last_sample_wall = 0.0
        self.prev_rate = 0.0
        self.last_command = 0.0 if self.resumed is None else self.resumed.state["gamma"]  # a re-send of its sample
        self.max_abs_gamma = 0.0
        self.pub_cmd = self.create_publisher(WrenchStamped, c.COMMAND, c.QOS_CONTROL)
        self.msg_cmd = cv.wrench_msg(0.0, 0)  # reused: publish serialises it
        self.pub_state = self.create_publisher(JointState, c.CONTROLLER_STATE, c.QOS_MONITOR)
        # resumed: join the live stream (volatile), not the plant's 1000-sample history of the time it was down,
        # which would reach the thruster as a burst of stale commands
        qos = c.QOS_CONTROL if self.resumed is None else QoSProfile(
            history=c.QOS_CONTROL.history, depth=c.QOS_CONTROL.depth, reliability=c.QOS_CONTROL.reliability,
            durability=DurabilityPolicy.VOLATILE)
        self.create_subscription(PointStamped, c.SENSOR_DISPLACEMENT, lambda m: self.on_signal(m.header.stamp, 0, m.point.x), qos)
        self.create_subscription(Vector3Stamped, c.SENSOR_SLOPE, lambda m: self.on_signal(m.header.stamp, 1, m.vector.x), qos)
        self.create_subscription(Vector3Stamped, c.SENSOR_SHEAR, lambda m: self.on_signal(m.header.stamp, 2, m.vector.x), qos)
        self.window = dg.Window()
        self.diag = dg.Diagnostics(self, hardware_id=f"controller {self.controller.name}", extra=self.diag_values)
        self.diag.set("controller", self.controller.name)
        self.diag.set("checkpoint", self.checkpoint_path or "off")
        self.checkpoints = checkpoint.BackgroundWriter(Path(self.checkpoint_path)) if self.checkpoint_path else None
        self.checkpoint_errors_seen = 0
        for key in ("samples", "resent_answered", "incomplete_dropped"):
            self.diag.count(key, 0)
        self.get_logger().info(f"controller {self.controller.name} at {self.period_ns / 1e9:g} s")
        if self.resumed is not None:
            est = ", ".join(f"{n} = {self.controller.state[checkpoint.STATE[n]]:.6g}" for n in self.controller.logs
                            if n.endswith("_hat"))
            self.diag.set("resumed_from_s", self.resumed.stamp_ns / 1e9)
            self.get_logger().info(f"resumed from {self.checkpoint_path} (t = {self.resumed.stamp_ns / 1e9:g} s): {est}")

    def on_signal(self, msg_stamp, index: int, value: float) -> None:
        ns = cv.stamp_ns(msg_stamp)
        slot = self.pending.setdefault(ns, [None, None, None])
        slot[index] = value
        if any(v is None for v in slot):
            return
        del self.pending[ns]
        if ns <= self.last_ns:  # a re-sent sample: answer it again, unchanged
            self.pub_cmd.publish(cv.set_wrench(self.msg_cmd, self.last_command, ns))
            self.diag.count("resent_answered")
            return
        for old in [s for s in self.pending if s < ns]:  # incomplete older samples will never complete
            del self.pending[old]
            self.diag.count("incomplete_dropped")
            self.diag.raise_level(dg.WARN, "incomplete sensor samples dropped")
        gamma = self.controller.update(*slot)
        self.last_ns, self.last_command = ns, gamma
        self.max_abs_gamma = max(self.max_abs_gamma, abs(gamma))
        self.pub_cmd.publish(cv.set_wrench(self.msg_cmd, gamma, ns))
        self.diag.count("samples")
        self.last_sample_wall = time.monotonic()
        if ns % self.out_every_ns == 0 or ns == self.last_sample_ns:
            snap = self.controller.snapshot()  # gamma and the logged state: monitoring.CONTROLLER_STATE_FIELDS
            values = [*(snap[f] for f in CONTROLLER_SIGNALS), self.max_abs_gamma]
            self.pub_state.publish(cv.joint_state(mon.CONTROLLER_STATE_FIELDS, values, ns))
            if self.checkpoint_path:
                self.write_checkpoint(ns)

    def write_checkpoint(self, ns: int) -> None:
        """The state after sample `ns`: its text taken here (microseconds), the file written atomically by the
        writer's thread (a file system can take milliseconds: never inside the control callback)."""
        self.checkpoints.submit(checkpoint.take(self.controller, ns).to_json())

    def diag_values(self) -> dict:
        """Per-report values: sample rate against the expected one (realtime), last stamp answered."""
        self.window.advance()
        samples = self.diag.counters.get("samples", 0)
        rate = self.window.rate("samples", samples)
        # only a window the samples ran all through (not the run's first or last, nor a stop of the plant)
        steady = self.prev_rate > 0 and self.last_ns != self.last_sample_ns
        if steady and rate > 0 and time.monotonic() - self.last_sample_wall < 0.2:
            self.diag.raise_level(*dg.rate_level(rate, self.expected_hz))
        self.prev_rate = rate
        out: dict = {"sample_rate_hz": round(rate, 3), "expected_rate_hz": round(self.expected_hz, 3),
                     "last_stamp_s": max(self.last_ns, 0) / 1e9}
        if self.checkpoints is not None:
            w = self.checkpoints
            out.update(checkpoints_written=w.written, checkpoint_errors=w.errors)
            if w.errors > self.checkpoint_errors_seen:
                self.checkpoint_errors_seen = w.errors
                self.diag.raise_level(dg.ERROR, f"checkpoint {self.checkpoint_path} not written: {w.last_error}")
        return out

    def destroy_node(self) -> None:
        if self.checkpoints is not None:
            self.checkpoints.close()  # the last state submitted reaches the file
        super().destroy_node()



def main(args=None) -> int:
    return run_node(ControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
