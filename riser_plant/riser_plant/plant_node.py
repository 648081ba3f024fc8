# PYTHON_ARGCOMPLETE_OK
"""`plant`: the FD vessel-riser model as a ROS 2 node.

Publishes the boundary sensors (displacement, slope, shear) of sample k stamped with simulation time t_k,
waits (lockstep) or paces itself (realtime) for the thrust of sample k, advances the core FD model by the
sample period with that thrust held, and repeats. Also publishes /clock, the riser profile, its state and
its metrics at the output period. All numerics are riser_core's (plant_advance): a lockstep run reproduces
`riser-sim run` of the same parameters.
"""
from __future__ import annotations

import math
import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from nav_msgs.msg import Path
from geometry_msgs.msg import PointStamped, Vector3Stamped

from riser_core.errors import RiserError
from riser_core.faults import SENSORS, Faults
from riser_core.tables.layouts import PLANT_SIGNALS, TIMING
from riser_core.plant.fd_plant import new_track
from riser_core.plant.sensors import Sensors
from riser_core.runs.simulation import make_plant
from riser_core.sampling import SampleGrid
from riser_msgs_py import contract as c
from riser_msgs_py import convert as cv
from riser_msgs_py import diagnostics as dg
from riser_msgs_py import monitoring as mon
from riser_msgs_py import wire
from riser_plant.fault_report import FaultReporter
from riser_msgs_py.node_utils import load_params, make_executor, refuse_runtime_changes, run_node, running, startup, warm_up

MODES = ("lockstep", "realtime")


class LatencyLog:
    """Sensor-to-thrust latencies [s] in a growing array: O(1) per sample, percentiles on demand."""

    def __init__(self) -> None:
        self.values = np.empty(4096)
        self.n = 0
        self._max = -np.inf
        self.total = 0.0

    def add(self, seconds: float) -> None:
        if self.n == self.values.shape[0]:
            self.values = np.concatenate((self.values, np.empty_like(self.values)))
        self.values[self.n] = seconds
        self.n += 1
        self.total += seconds
        if seconds > self._max:
            self._max = seconds

    @property
    def max(self) -> float:
        return self._max if self.n else float("nan")

    @property
    def mean(self) -> float:
        return self.total / self.n if self.n else float("nan")

    def percentiles(self, *q: float) -> tuple[float, ...]:
        if not self.n:
            return tuple(float("nan") for _ in q)
        return tuple(float(v) for v in np.percentile(self.values[:self.n], q))


class PlantNode(Node):
    """Sensors out, thrust in; lockstep or real-time pacing."""

    def __init__(self, node_name: str = "plant", **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        with startup(self):
            self.params = load_params(self, "plant parameters")
            self._setup_model()
            warm_up(self.plant, self.faults, self.sensors)
        refuse_runtime_changes(self)
        self.fault_report = FaultReporter(self, self.faults, SENSORS, self.samples_total - 1)  # on /riser/faults
        self.sensed: tuple[int, tuple[float, float, float]] = (-1, (0.0, 0.0, 0.0))  # (k, readings) sent
        self.rejected = 0  # thrust messages rejected as non-finite
        # the control-loop topics are written and read by riser_msgs_py.wire's struct codecs (checked at start)
        self.pub_disp = wire.fast_publisher(self.create_publisher(PointStamped, c.SENSOR_DISPLACEMENT, c.QOS_CONTROL))
        self.pub_slope = wire.fast_publisher(self.create_publisher(Vector3Stamped, c.SENSOR_SLOPE, c.QOS_CONTROL))
        self.pub_shear = wire.fast_publisher(self.create_publisher(Vector3Stamped, c.SENSOR_SHEAR, c.QOS_CONTROL))
        self.pub_clock = wire.fast_publisher(self.create_publisher(Clock, c.CLOCK, c.QOS_CLOCK))
        self.pub_profile = wire.fast_publisher(self.create_publisher(Path, c.PROFILE, c.QOS_MONITOR))
        self.pub_state = self.create_publisher(JointState, c.PLANT_STATE, c.QOS_MONITOR)
        self.pub_metrics = self.create_publisher(JointState, c.PLANT_METRICS, c.TOPICS[c.PLANT_METRICS].qos)
        wire.subscribe(self, WrenchStamped, c.THRUST, self.on_thrust, c.QOS_CONTROL)
        self.msg_clock = cv.clock_msg(0)
        self.msg_profile = cv.profile_msg(self.plant.grid.s, self.plant.p, self.plant.riser.w, 0)
        self.msg_disp = cv.displacement_msg(0.0, 0)
        self.msg_slope = cv.slope_msg(0.0, 0)
        self.msg_shear = cv.shear_msg(0.0, self.EI, 0)
        self.started = False
        self.pacing = False  # realtime: the wall clock runs once sample 0's thrust is in (on_thrust)
        self.finished = False
        self.start_wall = time.monotonic()
        self.k = 0  # current sample
        self.tau = 0.0  # thrust held [N]
        self.latest_thrust: tuple[int, float] | None = None  # (stamp ns, tau) most recent received
        self.sent_wall: dict[int, float] = {}  # sample stamp -> wall time its sensors were published
        self.latency = LatencyLog()
        self.pending_monitoring: tuple | None = None  # (stamp ns, state, p, metrics) not yet published
        self.late = 0
        # consecutive late samples now and the longest such run: a stall of the machine is one long run, a plant
        # paced wrongly is late all along (ahead of its instants) or every other sample (a period behind)
        self.late_run = self.late_run_max = 0
        self.last_sent_wall = 0.0
        self.thrust_timeout = float(self.params["hil.thrust_timeout"])
        # realtime: a thrust stamped this far behind the current sample is a stale report (one held up in the
        # middleware or the executor while the plant ran on), never the thruster's present output
        self.stale_ns = int(round(self.thrust_timeout * self.rtf * 1e9))
        self.last_thrust_wall = math.inf  # realtime: wall time of the latest thrust received (on_thrust)
        self.lost_since: float | None = None  # simulated time [s] since which no thrust has come, if it is lost
        self.start_timer = self.create_timer(0.02, self.try_start)
        self.window = dg.Window()
        self.lat_seen = 0  # latencies already reported
        self.diag = dg.Diagnostics(self, hardware_id=f"FD vessel-riser model, N = {self.plant.grid.N}",
                                   extra=self.diag_values)
        self.diag.set("mode", self.mode)
        self.diag.count("resends", 0)
        self.get_logger().info(
            f"plant ready: N = {self.plant.grid.N}, dt = {self.plant.dt:g} s, sample period {self.period:g} s, "
            f"mode {self.mode}, duration {self.duration:g} s")

    # ---- set-up ----
    def _setup_model(self) -> None:
        p = self.params
        self.plant = make_plant(p)  # grid.integrator: fd (Plant) or exact (one transition per sample)
        self.grid = SampleGrid.from_params(p)  # the sample grid every driver shares
        self.n_sub, self.period, self.period_ns = self.grid.n_ctrl, self.grid.period, self.grid.period_ns
        if abs(self.period_ns / 1e9 - self.period) > 1e-15:
            raise RiserError(f"control.period = {self.period!r} s is not a whole number of nanoseconds")
        self.out_every = self.grid.out_every
        self.mode = str(p["hil.mode"])
        if self.mode not in MODES:
            raise RiserError(f"hil.mode: unknown mode '{self.mode}'; allowed: {', '.join(MODES)}")
        self.duration = self.grid.duration
        self.samples_total = self.grid.samples
        self.rtf = float(p["hil.real_time_factor"])
        if not self.rtf > 0:
            raise RiserError(f"hil.real_time_factor must be > 0, got {self.rtf}")
        self.plant.track = new_track(float(p["output.band"]),
                                     (self.duration - float(p["output.rms_window"])) if self.duration > 0 else np.inf)
        self.EI = float(p["riser.EI"])
        clock_period = float(p["hil.clock_period"])
        self.clock_every = 1 if clock_period == 0.0 else max(1, int(round(clock_period / self.period)))
        self.limit = float(p["output.divergence_limit"])
        self.faults = Faults.from_params(p, self.period)  # faults.file: the plant applies the sensor faults
        self.sensors = Sensors(p, self.period)  # sensors.*: the sensor models, applied before the faults

    def graph_ready(self) -> bool:
        """Every sensor has a subscriber, thrust and command their ends, and the monitors (riser-hil, a
        recorder) subscribe to the plant's monitoring topics and to the controller state."""
        monitors = int(self.params["hil.expected_monitors"])
        return (all(pub.get_subscription_count() > 0 for pub in (self.pub_disp, self.pub_slope, self.pub_shear))
                and self.count_publishers(c.THRUST) > 0
                and self.count_publishers(c.COMMAND) > 0 and self.count_subscribers(c.COMMAND) > 0
                and all(pub.get_subscription_count() >= monitors
                        for pub in (self.pub_state, self.pub_profile, self.pub_metrics))
                and self.count_subscribers(c.CONTROLLER_STATE) >= monitors)

    def try_start(self) -> None:
        if self.started or not self.graph_ready():
            return
        self.started = True
        self.start_wall = time.monotonic()
        self.start_timer.cancel()
        self.get_logger().info("graph connected: starting")
        self.publish_sample()
        # lockstep: every overdue sample is re-sent; realtime: only sample 0, until the loop is closed
        self.resend_timer = self.create_timer(float(self.params["hil.resend_timeout"]), self.resend)

    # ---- the loop ----
    @property
    def t_ns(self) -> int:
        return self.k * self.period_ns

    def publish_sample(self) -> None:
        """Sensors, then clock, of the current sample (message objects are reused: publish serialises them).

        The sensors go first: they start the control loop; /clock is for use_sim_time followers."""
        ns = self.t_ns
        y0, y1, y3 = self.readings()
        st = cv.stamp(ns)
        self.msg_disp.header.stamp = st
        self.msg_disp.point.x = float(y0)
        self.pub_disp.publish(self.msg_disp)
        self.msg_slope.header.stamp = st
        self.msg_slope.vector.x = float(y1)
        self.pub_slope.publish(self.msg_slope)
        self.msg_shear.header.stamp = st
        self.msg_shear.vector.x = float(y3)
        self.msg_shear.vector.y = float(self.EI * y3)
        self.pub_shear.publish(self.msg_shear)
        now = time.monotonic()
        if self.k % self.clock_every == 0:
            self.msg_clock.clock = st
            self.pub_clock.publish(self.msg_clock)
        self.sent_wall[ns] = now
        self.last_sent_wall = now
        if len(self.sent_wall) > 4096:  # thrusts that never came (realtime): forget the oldest
            for old in sorted(self.sent_wall)[:2048]:
                del self.sent_wall[old]

    def readings(self) -> tuple[float, float, float]:
        """What the sensors report for the current sample: the plant's boundary signals through the sensor models
        (sensors.*) and the sensor faults of the faults file, computed once per sample (a re-sent sample repeats
        them)."""
        if self.sensed[0] != self.k:
            y = self.plant.boundary()
            if self.sensors.enabled:
                y = self.sensors.apply(self.k, *y)
            if self.fault_report:
                y = self.faults.sensors(self.k, *y)
                self.fault_report.update(self.k, self.t_ns)
            self.sensed = (self.k, y)
        return self.sensed[1]

    def on_thrust(self, msg) -> None:
        """A thrust: a WrenchStamped or its view (riser_msgs_py.wire)."""
        ns, tau = cv.read_wrench(msg)
        if not math.isfinite(tau):  # never integrated: the thrust held stays in force (as the fused loop does)
            self.rejected += 1
            if self.rejected == 1 or self.rejected % 1000 == 0:
                self.get_logger().error(f"rejected a non-finite thrust ({tau}) for t = {ns / 1e9:g} s: holding "
                                        f"{self.tau:g} N ({self.rejected} rejected so far)")
            tau = self.tau
            self.diag.count("rejected_thrust")  # callbacks run only once __init__ (which makes diag) has returned
            self.diag.raise_level(dg.ERROR, "rejected a non-finite thrust")
        if self.mode == "realtime" and self.pacing and ns < self.t_ns - self.stale_ns:
            # neither applied nor taken as a sign of life: the thrust-loss timeout runs on
            self.diag.count("stale_thrust")
            self.diag.raise_level(dg.WARN, "ignored stale thrust")
            stale = self.diag.counters["stale_thrust"]
            if stale == 1 or stale % 1000 == 0:
                self.get_logger().warn(f"ignored a stale thrust for t = {ns / 1e9:g} s at t = {self.t_ns / 1e9:g} s "
                                       f"(over hil.thrust_timeout = {self.thrust_timeout:g} s behind; "
                                       f"{stale} so far)")
            return
        self.last_thrust_wall = time.monotonic()
        if self.lost_since is not None:
            self.get_logger().info(f"thrust received again at t = {self.t_ns / 1e9:g} s")
            self.lost_since = None
            self.diag.release("thrust lost")
        sent = self.sent_wall.pop(ns, None)
        if sent is not None and ns > 0:  # sample 0 waits for discovery: not a steady-state latency
            self.latency.add(time.monotonic() - sent)
        if self.latest_thrust is None or ns >= self.latest_thrust[0]:
            self.latest_thrust = (ns, tau)
        if self.mode == "realtime" and self.started and not self.pacing and ns == 0:
            # the loop is closed end to end: the wall clock starts now. Pacing from the first publication would
            # count as late every sample of a slow discovery (DDS matches one side of a hop up to ~2.5 s after
            # the other), which is start-up, not loop latency
            self.pacing = True
            self.start_wall = time.monotonic()
        if self.mode == "lockstep" and self.started and not self.finished and ns >= self.t_ns:
            self.tau = tau
            self.step()
        elif self.pending_monitoring is not None and ns >= self.t_ns:
            self.flush_monitoring()  # realtime: this sample's loop is closed; the plant idles until its tick

    def resend(self) -> None:
        """Lockstep: the thrust of the current sample is overdue; publish its sensors again (realtime: sample 0's,
        until the loop is closed and pacing starts)."""
        if self.mode == "realtime" and self.pacing:
            return
        if not self.finished and time.monotonic() - self.last_sent_wall > float(self.params["hil.resend_timeout"]):
            self.get_logger().warn(f"no thrust for t = {self.t_ns / 1e9:.6f} s yet: re-sending its sensors")
            self.publish_sample()
            self.diag.count("resends")
            if self.k > 0:  # sample 0 waits for discovery: start-up, not a fault
                self.diag.raise_level(dg.WARN, f"no thrust for t = {self.t_ns / 1e9:.6f} s: sensors re-sent")

    def seconds_to_tick(self) -> float | None:
        """Realtime: wall seconds until the current sample's period ends (the next sample instant)."""
        if self.mode != "realtime" or not self.pacing or self.finished:
            return None
        return self.start_wall + (self.k + 1) * self.period / self.rtf - time.monotonic()

    def tick(self) -> None:
        """Realtime: every sample whose period has ended on the wall clock is closed, in order: it gets the
        thrust that arrived for it, or holds the latest one received (the thruster's output: normally the previous
        sample's, after a controller loss the actuator watchdog's zero) and counts as late. spin_plant calls this at each
        sample instant t0 + (k+1) period / rtf; due samples are computed from the start time, so a late wake-up
        never slows the pacing down (it closes several samples at once, all but the last unanswered: late)."""
        due = int((time.monotonic() - self.start_wall) * self.rtf / self.period)
        while not self.finished and self.k < due:
            if self.latest_thrust is not None and self.latest_thrust[0] >= self.t_ns:
                self.tau = self.latest_thrust[1]
                self.late_run = 0
            else:
                self.late += 1
                self.late_run += 1
                self.late_run_max = max(self.late_run_max, self.late_run)
                if self.latest_thrust is not None:  # the thruster's latest output: the previous sample's thrust,
                    self.tau = self.latest_thrust[1]  # or the zero of the actuator's watchdog (stamped by its clock)
            if time.monotonic() - self.last_thrust_wall > self.thrust_timeout:
                self.thrust_lost()  # no driver answers: zero thrust, as a drive stops on a lost heartbeat
            self.step()

    def step(self) -> None:
        """Advance one sample period with tau held and publish the next sample's sensors.

        The monitoring of a sample at the output period is snapshotted here (a few floats and a copy of p) and
        built and published off the control loop's critical path: in lockstep right after the next sensors, in
        realtime once the next thrust has arrived (the plant is idle until its next tick then)."""
        if self.k % self.out_every == 0:
            self.flush_monitoring()
            self.pending_monitoring = self.snapshot(self.tau)
        self.plant.advance(self.tau, self.n_sub)
        self.k += 1
        if not np.all(np.abs(self.plant.p) < self.limit):  # also catches inf and nan
            self.get_logger().error(
                f"the closed loop diverged at t = {self.t_ns / 1e9:g} s: max |p| = {float(np.max(np.abs(self.plant.p))):g} m "
                f"is not below output.divergence_limit = {self.limit:g} m; integration stopped, final metrics "
                "published (done = 2)")
            self.diag.hold("diverged", dg.ERROR, f"diverged at t = {self.t_ns / 1e9:g} s: stopped")
            self.finish(diverged=True)
            return
        if self.samples_total >= 0 and self.k >= self.samples_total:
            self.finish()
            return
        self.publish_sample()
        if self.mode == "lockstep":
            self.flush_monitoring()

    def snapshot(self, tau: float, done: float = 0.0) -> tuple:
        """What the monitoring messages of the current sample say, copied now (cheap); see flush_monitoring."""
        y0, y1, y3 = self.plant.boundary()
        signals = {"p_tip": y0, "slope": y1, "shear3": y3, "tau": tau, "d": self.plant.disturbance()}
        state = (*(signals[name] for name in PLANT_SIGNALS), self.k)  # monitoring.PLANT_STATE_FIELDS
        return self.t_ns, state, self.plant.p.copy(), self.metric_values(done)

    def flush_monitoring(self) -> None:
        """Publish the pending monitoring snapshot, if any."""
        if self.pending_monitoring is not None:
            snap, self.pending_monitoring = self.pending_monitoring, None
            self.publish_monitoring(snap)

    def publish_monitoring(self, snap: tuple) -> None:
        """Build and publish the state, profile and metric messages of a snapshot."""
        ns, state, p, metrics = snap
        self.pub_state.publish(cv.joint_state(mon.PLANT_STATE_FIELDS, state, ns))
        self.pub_profile.publish(cv.fill_profile(self.msg_profile, p.tolist(), ns))
        self.pub_metrics.publish(cv.joint_state(mon.METRIC_FIELDS, metrics, ns))

    def metric_values(self, done: float) -> list[float]:
        """monitoring.METRIC_FIELDS: t, the metric accumulator as it is, the HIL timing. Latency percentiles
        need a sort of the whole run: they are computed once, for the final message (done != 0), and are NaN
        while the run goes on."""
        p50, p99 = self.latency.percentiles(50, 99) if done else (np.nan, np.nan)
        timing = {"late_samples": self.late, "samples": self.k, "latency_p50": p50, "latency_p99": p99,
                  "latency_max": self.latency.max, "latency_mean": self.latency.mean,
                  "wall": time.monotonic() - self.start_wall, "rejected_thrust": self.rejected, "done": done}
        return [self.t_ns / 1e9, *self.plant.track.tolist(), *(timing[name] for name in TIMING.names)]

    def finish(self, diverged: bool = False) -> None:
        """End of the run: the final state (thrust still held), profile and metrics (latched; done = 1, or 2
        if the loop diverged)."""
        self.finished = True
        self.flush_monitoring()
        self.publish_monitoring(self.snapshot(self.tau, done=2.0 if diverged else 1.0))
        self.pub_clock.publish(cv.clock_msg(self.t_ns))
        self.fault_report.final(self.t_ns)
        p50, p99 = self.latency.percentiles(50, 99)
        self.get_logger().info(
            f"run complete: t = {self.t_ns / 1e9:g} s, {self.k} samples, late {self.late} (longest run "
            f"{self.late_run_max}), latency p50 "
            f"{1e3 * p50:.3f} ms p99 {1e3 * p99:.3f} ms max {1e3 * self.latency.max:.3f} ms, "
            f"{self.t_ns / 1e9 / (time.monotonic() - self.start_wall):.2f}x real time")


    def thrust_lost(self) -> None:
        """Realtime: no thrust for hil.thrust_timeout (wall): hold zero thrust until one arrives; ERROR while it
        lasts, once logged."""
        self.tau = 0.0
        if self.lost_since is None:
            self.lost_since = self.t_ns / 1e9
            text = f"no thrust for {self.thrust_timeout:g} s (t = {self.lost_since:g} s): zero thrust held"
            self.get_logger().error(text)
            self.diag.count("thrust_losses")
            self.diag.hold("thrust lost", dg.ERROR, text)

    def diag_values(self) -> dict:
        """Per-report values and the late-sample level (riser_msgs_py.diagnostics.late_level, realtime)."""
        self.window.advance()
        samples = self.window.delta("samples", self.k)
        late = self.window.delta("late", self.late)
        if self.mode == "realtime" and self.pacing:
            self.diag.raise_level(*dg.late_level(int(late), int(samples)))
        lat = self.latency.values[self.lat_seen:self.latency.n]
        self.lat_seen = self.latency.n
        expected = self.rtf / self.period if self.mode == "realtime" and self.pacing and not self.finished else 0.0
        state = ("diverged" if "diverged" in self.diag.held else "finished" if self.finished else
                 "running" if self.started else "waiting for the graph")
        return {"state": state, "samples": self.k, "late_samples": self.late, "late_last_period": int(late),
                "late_run_max": self.late_run_max,
                "sample_rate_hz": round(samples / self.window.span, 3) if self.window.span > 0 else 0.0,
                "expected_rate_hz": round(expected, 3), "t_s": self.t_ns / 1e9,
                "latency_mean_ms": round(1e3 * float(lat.mean()), 4) if lat.size else "nan",
                "latency_max_ms": round(1e3 * float(lat.max()), 4) if lat.size else "nan"}


def spin_plant(node: PlantNode, executor=None, drain=None) -> None:
    """Spin until shutdown; in realtime mode wake exactly at each sample instant (no periodic timer, whose
    phase against the start time would be arbitrary) and close the sample there, serving callbacks between.

    `executor`: one that already serves other nodes of this process as well (riser-twin); default: a new one
    for this node alone. `drain`: delivers messages handed over in-process (riser_plant.bringup.twin.LocalBus) and
    returns True if it delivered any (then the executor is only polled, not waited on)."""
    if executor is None:
        executor = make_executor()
        executor.add_node(node)
    while running():
        busy = drain is not None and drain()
        wait = node.seconds_to_tick()
        executor.spin_once(timeout_sec=0.0 if busy else 0.1 if wait is None else max(0.0, wait))
        if wait is not None:
            node.tick()


def main(args=None) -> int:
    return run_node(PlantNode, args, body=spin_plant, cli=True)


if __name__ == "__main__":
    raise SystemExit(main())
