"""`controller`: boundary signals in, thrust command out, with riser_core's controllers.

Collects the three sensor topics of one sample (matched exactly by stamp), runs the selected controller
(`control.controller`, the same names as `riser-sim`; backward differences, adaptive laws and the backlash
inverse are riser_core's), and publishes the command gamma stamped with the sample time. A sample seen
again (the plant re-sends after a timeout) is answered with the same command, not recomputed.
"""
from __future__ import annotations

from geometry_msgs.msg import PointStamped, Vector3Stamped, WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState

from riser_core.controllers import Controller
from riser_core.layouts import CONTROLLER_SIGNALS
from riser_core.simulation import steps_in
from riser_msgs_py import contract as c
from riser_msgs_py import convert as cv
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
        refuse_runtime_changes(self)
        self.pending: dict[int, list] = {}  # stamp -> [p(w), p'(w), p'''(w)] as they arrive
        self.last_ns = -1
        self.last_command = 0.0
        self.max_abs_gamma = 0.0
        self.pub_cmd = self.create_publisher(WrenchStamped, c.COMMAND, c.QOS_CONTROL)
        self.msg_cmd = cv.wrench_msg(0.0, 0)  # reused: publish serialises it
        self.pub_state = self.create_publisher(JointState, c.CONTROLLER_STATE, c.QOS_MONITOR)
        self.create_subscription(PointStamped, c.SENSOR_DISPLACEMENT, lambda m: self.on_signal(m.header.stamp, 0, m.point.x), c.QOS_CONTROL)
        self.create_subscription(Vector3Stamped, c.SENSOR_SLOPE, lambda m: self.on_signal(m.header.stamp, 1, m.vector.x), c.QOS_CONTROL)
        self.create_subscription(Vector3Stamped, c.SENSOR_SHEAR, lambda m: self.on_signal(m.header.stamp, 2, m.vector.x), c.QOS_CONTROL)
        self.get_logger().info(f"controller {self.controller.name} at {self.period_ns / 1e9:g} s")

    def on_signal(self, msg_stamp, index: int, value: float) -> None:
        ns = cv.stamp_ns(msg_stamp)
        slot = self.pending.setdefault(ns, [None, None, None])
        slot[index] = value
        if any(v is None for v in slot):
            return
        del self.pending[ns]
        if ns <= self.last_ns:  # a re-sent sample: answer it again, unchanged
            self.pub_cmd.publish(cv.set_wrench(self.msg_cmd, self.last_command, ns))
            return
        for old in [s for s in self.pending if s < ns]:  # incomplete older samples will never complete
            del self.pending[old]
        gamma = self.controller.update(*slot)
        self.last_ns, self.last_command = ns, gamma
        self.max_abs_gamma = max(self.max_abs_gamma, abs(gamma))
        self.pub_cmd.publish(cv.set_wrench(self.msg_cmd, gamma, ns))
        if ns % self.out_every_ns == 0 or ns == self.last_sample_ns:
            snap = self.controller.snapshot()  # gamma and the logged state: monitoring.CONTROLLER_STATE_FIELDS
            values = [*(snap[f] for f in CONTROLLER_SIGNALS), self.max_abs_gamma]
            self.pub_state.publish(cv.joint_state(mon.CONTROLLER_STATE_FIELDS, values, ns))


def main(args=None) -> int:
    return run_node(ControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
