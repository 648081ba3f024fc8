# PYTHON_ARGCOMPLETE_OK
"""`controller`: boundary signals in, thrust command out, with riser_core's controllers.

Collects the three sensor topics of one sample (matched exactly by stamp), runs the selected controller
(`control.controller`, the same names as `riser-sim`; backward differences, adaptive laws and the backlash
inverse are riser_core's), and publishes the command gamma stamped with the sample time, signed with the run's
key (hil.command_key; riser_msgs_py.command_auth: header.frame_id = this node's name, link id, freshness value and
tag; the actuator applies only commands whose tag it verifies). A sample seen again (the plant re-sends after a
timeout) is answered with the same command, not recomputed.

Inputs are guarded (riser_core.control.guards.InputGuard, `guard.*` parameters): a sample with a NaN or inf value, an
out-of-order or duplicate stamp never reaches the law; neither does silence: once no complete sample has come
for guard.stale_timeout (wall), every incomplete sample that lacks only silent sensors is answered. Those samples
get the safe command (hold the last good command, or ramp it to zero); each episode is logged once (WARN)
and held on /diagnostics; the first good sample after a gap resumes the law with its differences bridged.

Checkpoint (hil.checkpoint = a path): the controller state (riser_core.control.checkpoint) is written atomically at
every output period; with hil.resume = true a restarted controller starts from it (its estimates exactly),
and answers only samples newer than the checkpoint. Health on /diagnostics (riser_msgs_py.diagnostics).

Run-time tuning: the gains, estimator tunings and thruster limits of tables.descriptors.RUNTIME_KEYS may be set
through the parameter service while the node runs (every other parameter is declared read-only). A change is
checked when it is set, as a parameter file is (refused with the reason, the values in force unchanged), and put
in force before the next sample the node runs, never within one; it is logged, and rcl publishes it on
/parameter_events (which the recorder records by default). docs/parameters.md.
"""
from __future__ import annotations

import time
from pathlib import Path

from geometry_msgs.msg import PointStamped, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Path as PathMsg
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState

from riser_core.control import checkpoint
from riser_core.control.controllers import Controller, Tuning
from riser_core.errors import ConfigError
from riser_core.params import merge
from riser_core.control.guards import Episode, GuardConfig, InputGuard, Verdict, bridge_gap
from riser_core.tables.descriptors import RUNTIME_KEYS
from riser_core.tables.layouts import CONTROLLER_SIGNALS
from riser_core.sampling import SampleGrid
from riser_msgs_py import command_auth
from riser_msgs_py import contract as c
from riser_msgs_py import convert as cv
from riser_msgs_py import monitoring as mon
from riser_msgs_py import diagnostics as dg
from riser_msgs_py import wire
from riser_msgs_py.diagnostics import WARN
from riser_msgs_py.node_utils import load_params, run_node, startup, warm_up


class ControllerNode(Node):
    def __init__(self, node_name: str = "controller", **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        with startup(self):
            params = load_params(self, "controller parameters", tunable=RUNTIME_KEYS)
            grid = SampleGrid.from_params(params)  # the sample grid every driver shares
            self.period_ns = grid.period_ns
            self.controller = Controller(params["control.controller"], params, grid.period)
            warm_up(self.controller)
            self.out_every_ns = cv.seconds_to_ns(grid.n_out * grid.dt)
            self.last_sample_ns = grid.last_sample_ns
            self.guard = InputGuard(GuardConfig.from_params(params, self.period_ns))
            self.checkpoint_path = str(params["hil.checkpoint"])
            self.resumed: checkpoint.Checkpoint | None = None
            if self.checkpoint_path and not Path(self.checkpoint_path).parent.is_dir():
                raise ConfigError(f"hil.checkpoint: the folder of {self.checkpoint_path} does not exist")
            if params["hil.resume"]:
                if not self.checkpoint_path:
                    raise ConfigError("hil.resume is true but hil.checkpoint (the checkpoint file) is not set")
                self.resumed = checkpoint.restore(self.checkpoint_path, self.controller)
            realtime = params["hil.mode"] == "realtime"
            self.lockstep = not realtime
            self.expected_hz = float(params["hil.real_time_factor"]) / grid.period if realtime else 0.0
            command_key = command_auth.key_from_param(str(params["hil.command_key"]))  # one line and exit 2 if unusable
        # run-time tuning (tables.descriptors.RUNTIME_KEYS; every other key is declared read-only): a change is
        # checked as at start when it is set, and put in force at the next sample the node runs (run_sample)
        self.params = dict(params)  # the values in force, or accepted and in force from the next sample
        self.tunings: list[tuple[Tuning, dict]] = []
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.window = dg.Window()
        self.diag = dg.Diagnostics(self, hardware_id=f"controller {self.controller.name}", extra=self.diag_values)
        self.pending: dict[int, list] = {}  # stamp -> [p(w), p'(w), p'''(w)] as they arrive
        self.reported: Episode | None = None  # the guard's episode last logged (once per episode)
        self.last_ns = -1
        self.last_command = 0.0
        self.last_sample_wall = 0.0
        self.prev_rate = 0.0
        if self.resumed is not None:  # samples up to the checkpoint's are answered, not run (a re-send: its gamma)
            self.last_ns, self.last_command = self.resumed.stamp_ns, float(self.resumed.state["gamma"])
            self.guard.commanded(self.last_ns, self.last_command)
        self.max_abs_gamma = 0.0
        self.pub_cmd = wire.fast_publisher(self.create_publisher(WrenchStamped, c.COMMAND, c.QOS_CONTROL))
        self.msg_cmd = cv.wrench_msg(0.0, 0)  # reused: publish serialises it
        # every command is signed (riser_msgs_py.command_auth); without a key it names this node only
        self.signer = command_auth.Signer(command_key, self.get_name()) if command_key is not None else None
        self.msg_cmd.header.frame_id = self.get_name()
        self.pub_state = self.create_publisher(JointState, c.CONTROLLER_STATE, c.QOS_MONITOR)
        # resumed: join the live stream (volatile), not the plant's 1000-sample history of the time it was down,
        # which would reach the thruster as a burst of stale commands
        qos = c.QOS_CONTROL if self.resumed is None else QoSProfile(
            history=c.QOS_CONTROL.history, depth=c.QOS_CONTROL.depth, reliability=c.QOS_CONTROL.reliability,
            durability=DurabilityPolicy.VOLATILE)
        # the sensors, the thrust and the command go through riser_msgs_py.wire's struct codecs (checked at start)
        wire.subscribe(self, PointStamped, c.SENSOR_DISPLACEMENT, lambda m: self.on_signal(m.header.stamp, 0, m.point.x), qos)
        wire.subscribe(self, Vector3Stamped, c.SENSOR_SLOPE, lambda m: self.on_signal(m.header.stamp, 1, m.vector.x), qos)
        wire.subscribe(self, Vector3Stamped, c.SENSOR_SHEAR, lambda m: self.on_signal(m.header.stamp, 2, m.vector.x), qos)
        # estimator: kalman is fed the thrust applied over the last period: /riser/thrust of the previous stamp
        self.thrusts: dict[int, float] = {}  # stamp -> thrust [N] delivered for it (the most recent few)
        self.parked: tuple[int, list] | None = None  # lockstep: a complete sample waiting for that thrust
        if self.controller.estimator.on:
            wire.subscribe(self, WrenchStamped, c.THRUST, self.on_thrust, c.QOS_CONTROL)
            est = self.controller.estimator
            self.pub_estimate = wire.fast_publisher(self.create_publisher(PathMsg, c.ESTIMATE_PROFILE, c.QOS_MONITOR))
            self.msg_estimate = cv.profile_msg(est.grid.s, est.profile(), float(params["riser.w"]), 0)
        steady = Clock(clock_type=ClockType.STEADY_TIME)  # wall time, also in lockstep (use_sim_time)
        self.create_timer(self.guard.cfg.check_period, self.check_stale, clock=steady)
        self.diag.set("controller", self.controller.name)
        self.diag.set("checkpoint", self.checkpoint_path or "off")
        self.checkpoints = checkpoint.BackgroundWriter(Path(self.checkpoint_path)) if self.checkpoint_path else None
        self.checkpoint_errors_seen = 0
        for key in ("samples", "incomplete_dropped"):
            self.diag.count(key, 0)
        self.get_logger().info(f"controller {self.controller.name} at {self.period_ns / 1e9:g} s; "
                               f"{self.guard.cfg.describe()}")
        if self.resumed is not None:
            est = ", ".join(f"{n} = {self.controller.state[checkpoint.STATE[n]]:.6g}" for n in self.controller.logs
                            if n.endswith("_hat"))
            self.diag.set("resumed_from_s", self.resumed.stamp_ns / 1e9)
            self.get_logger().info(f"resumed from {self.checkpoint_path} (t = {self.resumed.stamp_ns / 1e9:g} s): {est}")

    def on_signal(self, msg_stamp, index: int, value: float) -> None:
        ns = cv.stamp_ns(msg_stamp)
        self.guard.sensor_seen(index, ns, time.monotonic())
        slot = self.pending.setdefault(ns, [None, None, None])
        slot[index] = value
        if any(v is None for v in slot):
            if ns > self.guard.last_answered_ns and self.guard.answerable(slot):
                self.answer_unguarded(ns, Verdict(False, "stale", 0))  # a sensor is silent: safe command
            return
        del self.pending[ns]
        if self.controller.estimator.on and not self.thrust_ready(ns):
            self.parked = (ns, slot)  # lockstep: run once the thrust of the previous sample is in (on_thrust)
            return
        self.run_sample(ns, slot)

    def thrust_ready(self, ns: int) -> bool:
        """The estimator's input for sample ns is in: the thrust stamped one period earlier (lockstep; realtime
        takes the latest thrust received), or ns is the first sample or already answered."""
        return (not self.lockstep or ns <= 0 or ns - self.period_ns in self.thrusts
                or ns <= self.guard.last_answered_ns)

    def applied_thrust(self, stamp: int) -> float:
        """The thrust delivered for the sample stamped `stamp` (else the latest one received; 0 before any)."""
        if stamp in self.thrusts:
            return self.thrusts[stamp]
        return self.thrusts[max(self.thrusts)] if self.thrusts else 0.0

    def on_thrust(self, msg) -> None:
        """Keep the actuator's first answer to each command this node sent; a thrust for a stamp not commanded
        yet (the watchdog's zero before the first command, stamped by its clock) is not that answer."""
        ns = cv.stamp_ns(msg.header.stamp)
        if ns > self.last_ns or ns in self.thrusts:
            return
        self.thrusts[ns] = float(msg.wrench.force.x)
        if len(self.thrusts) > 256:
            for old in sorted(self.thrusts)[:128]:
                del self.thrusts[old]
        if self.parked is not None and self.thrust_ready(self.parked[0]):
            parked, self.parked = self.parked, None
            self.run_sample(*parked)

    def on_set_parameters(self, changes) -> SetParametersResult:
        """A change of run-time keys through the parameter service: checked now as a parameter file or `--set`
        is (type, allowed values, the controller's own checks across keys); refused with the reason and the values
        in force unchanged, or accepted and put in force at the next sample (`apply_tunings`)."""
        updates = {p.name: (list(p.value) if hasattr(p.value, "__len__") and not isinstance(p.value, str) else p.value)
                   for p in changes}
        refused = sorted(k for k in updates if k not in RUNTIME_KEYS)
        if refused:  # read-only keys are refused by rcl already; this covers a parameter outside the table
            return SetParametersResult(successful=False, reason=f"{', '.join(refused)}: read at start only; restart "
                                       "the node with the new value")
        try:
            new = merge(self.params, updates, "parameter service")
            tuning = self.controller.tuning(new)
        except ConfigError as exc:
            self.get_logger().warn(f"parameter change refused: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        diff = {k: (self.params[k], new[k]) for k in updates if self.params[k] != new[k]}
        self.params = new
        self.tunings.append((tuning, diff))
        return SetParametersResult(successful=True)

    def apply_tunings(self, ns: int) -> None:
        """Put the accepted changes in force before sample `ns` runs, and log them (what, old -> new, from when)."""
        changed: dict = {}
        for tuning, diff in self.tunings:
            self.controller.apply(tuning)
            for key, (old, new) in diff.items():
                changed[key] = (changed.get(key, (old,))[0], new)
        self.tunings.clear()
        if changed:
            text = ", ".join(f"{k} {old!r} -> {new!r}" for k, (old, new) in changed.items())
            self.get_logger().info(f"tuning in force from the sample at t = {ns / 1e9:.6f} s: {text}")
            self.diag.set("tuned_at_s", ns / 1e9)

    def run_sample(self, ns: int, slot: list) -> None:
        """A complete sample: the guard's verdict, then the law (with the estimator, if on) or the safe answer."""
        if self.tunings:
            self.apply_tunings(ns)
        verdict = self.guard.check(ns, *slot, time.monotonic())
        if not verdict.accept:  # never reaches the law: answered with the command in force or the safe one
            self.answer_unguarded(ns, verdict)
            return
        for old in [s for s in self.pending if s < ns]:  # incomplete older samples will never complete
            del self.pending[old]
            self.diag.count("incomplete_dropped")
            self.diag.raise_level(WARN, "incomplete sensor samples dropped")
        if verdict.gap > 1:  # good input after a gap: differences over the time actually elapsed
            bridge_gap(self.controller.kind, self.controller.gains, self.controller.state, *slot, verdict.gap)
            for m in range(verdict.gap - 1):  # the estimator predicts over the samples held out of the law
                self.controller.skip(1, self.applied_thrust(ns - (verdict.gap - m) * self.period_ns))
        gamma = self.controller.update(*slot, self.applied_thrust(ns - self.period_ns))
        ended = self.guard.commanded(ns, gamma)
        if ended is not None:
            self.get_logger().info(f"inputs good again at t = {ns / 1e9:.6f} s after {ended.rejected} sample(s) "
                                   f"held out of the law ({ended.reason}); gap {verdict.gap} sample(s), law resumed")
            self.diag.release("guard")
        self.last_ns, self.last_command = ns, gamma
        self.max_abs_gamma = max(self.max_abs_gamma, abs(gamma))
        self.send(gamma, ns)
        self.diag.count("samples")
        self.last_sample_wall = time.monotonic()
        if ns % self.out_every_ns == 0 or ns == self.last_sample_ns:
            snap = self.controller.snapshot()  # gamma and the logged state: monitoring.CONTROLLER_STATE_FIELDS
            values = [*(snap[f] for f in CONTROLLER_SIGNALS), self.max_abs_gamma]
            self.pub_state.publish(cv.joint_state(mon.CONTROLLER_STATE_FIELDS, values, ns))
            if self.controller.estimator.on:  # the riser's profile as the estimator reconstructs it
                self.pub_estimate.publish(cv.fill_profile(self.msg_estimate, self.controller.estimator.profile().tolist(), ns))
            if self.checkpoints is not None:
                self.write_checkpoint(ns)

    def send(self, gamma: float, ns: int) -> None:
        """Publish the command gamma [N] for the sample of stamp `ns`, signed when the run has a key."""
        cv.set_wrench(self.msg_cmd, gamma, ns)
        if self.signer is not None:
            self.signer.sign(self.msg_cmd)
        self.pub_cmd.publish(self.msg_cmd)

    def write_checkpoint(self, ns: int) -> None:
        """The state after sample `ns`: its text taken here (microseconds), the file written atomically by the
        writer's thread (a file system can take milliseconds: never inside the control callback)."""
        assert self.checkpoints is not None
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
        if getattr(self, "checkpoints", None) is not None:
            self.checkpoints.close()  # the last state submitted reaches the file
        super().destroy_node()

    def answer_unguarded(self, ns: int, verdict: Verdict) -> None:
        """Answer a sample the law does not run on (guards.InputGuard.answer), count and report it."""
        gamma = self.guard.answer(ns, verdict)
        if verdict.reason == "stale":  # answered in place of an incomplete sample: forget the older ones
            for old in [s for s in self.pending if s <= ns]:
                del self.pending[old]
        self.report_counts()
        if verdict.reason != "duplicate":
            self.last_ns, self.last_command = max(self.last_ns, ns), gamma
        self.send(gamma, ns)
        if self.guard.episode is not None and self.guard.episode is not self.reported:
            self.report_episode(ns)

    def report_episode(self, ns: int) -> None:
        ep = self.reported = self.guard.episode
        assert ep is not None
        what = {"nonfinite": "a NaN or inf sensor value", "out_of_order": "an out-of-order stamp",
                "stale": f"no complete sample for {self.guard.cfg.stale_timeout:g} s"}[ep.reason]
        safe = ("holding the last good command" if self.guard.cfg.safe_command == "hold" else
                f"ramping the command to 0 at {self.guard.cfg.ramp_rate:g} N/s")
        text = f"input guard: {what} at t = {ns / 1e9:.6f} s: {safe} until good samples return"
        self.get_logger().warn(text)
        self.diag.raise_level(WARN, text)  # the next report says so even if good input is back by then
        self.diag.hold("guard", WARN, text)

    def check_stale(self) -> None:
        """Wall-time timer: a silence starts a stale episode; the newest incomplete sample whose missing sensors
        are silent is answered (lockstep would otherwise wait for it forever; later ones are answered on arrival)."""
        if not self.context.ok():  # shutting down (SIGINT): the timer may still fire once
            return
        now = time.monotonic()
        if 0 <= self.last_sample_ns <= self.guard.last_answered_ns:
            return  # the run is over: silence is expected
        newest = max(self.pending, default=-1)
        self.guard.check_stale(now, max(newest, 0))
        if self.guard.episode is not None and self.guard.episode is not self.reported:
            self.report_episode(max(newest, self.guard.last_answered_ns, 0))
        if newest > self.guard.last_answered_ns and self.guard.overdue(self.pending[newest], now):
            self.answer_unguarded(newest, Verdict(False, "stale", 0))
        self.report_counts()

    def report_counts(self) -> None:
        """The guard's counters and state as /diagnostics values (guard.nonfinite, ..., guard.state)."""
        for key, value in self.guard.stats().items():
            self.diag.set(key, value)


def main(args=None) -> int:
    return run_node(ControllerNode, args, cli=True)


if __name__ == "__main__":
    raise SystemExit(main())
