# PYTHON_ARGCOMPLETE_OK
"""`recorder`: record topics of the graph into a rosbag2 MCAP bag (riser_plant.rosbag2), never deserializing.

    recorder --ros-args -p bag:=DIR [-p topics:="['/riser/command', '/rosout', ...]"] [-p all:=true]
             [-p exclude:=[...]] [-p params_file:=RUN/params.yaml] [-p duration:=S] [-p flush_period:=0.5]
             [-p expect_reports:="['plant', 'controller', ...]"]

What is recorded: `topics` (any topic of the graph, its type discovered from the graph), or with `all` every
topic the graph has and any that appears later, or by default every contract topic, /clock, /diagnostics and /parameter_events;
minus `exclude`. A topic is subscribed (raw) once it has a publisher: its type and the QoS profiles its
publishers offer are then known and written as the channel's offered_qos_profiles, as `ros2 bag record` does;
the subscription takes the strictest QoS every publisher offers (reliable, transient local) with a deep
history. Each message is written with its receive wall time as log time. A timer flushes (closes the zstd
chunk) every `flush_period` s, so a killed recorder loses at most that much. On SIGINT it keeps taking
what is still in flight, then closes the bag: until nothing arrived for `drain` s, and after a run that
ended (the plant's final metrics are in, RunEnd) not before every per-sample topic has its last sample;
and, with `expect_reports`, not before the bag holds a /diagnostics status of each node named there that is in
the graph (a node's report may come up to a second after its endpoint was matched: riser-hil names its nodes,
so that the bag of every run has their health); bounded by `drain_max` s. The log says what the drain took
and whether it ended quiet or on its bound (a graph still publishing, as after an interrupted realtime run,
never falls quiet: what the recorder had not taken by then is not in the bag).

Start gate. The plant starts once `hil.expected_monitors` nodes subscribe to /riser/plant/state. The recorder
subscribes to that topic last, only after every other requested topic has a publisher and a subscription (or
`ready_timeout` s passed), then prints `recorder: ready` (riser_plant.bringup.recording waits for it). So a graph that
counts the recorder as a monitor cannot start before the recorder sees every publisher, and the bag has sample
0 on.
"""
from __future__ import annotations

import importlib
import shutil
import struct
import time
from pathlib import Path
from typing import Optional

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from riser_plant import rosbag2
from riser_msgs_py import contract as c
from riser_msgs_py import diagnostics as dg
from riser_msgs_py.node_utils import make_executor, run_node, running

PARAMETER_EVENTS = "/parameter_events"  # rcl_interfaces/ParameterEvent: every parameter change of every node
# what is recorded when no topic is named (a gain tuned during the run is in the bag, with its time)
DEFAULT_TOPICS = (*c.RISER_TOPICS, c.CLOCK, c.DIAGNOSTICS, PARAMETER_EVENTS)
READER_DEPTH = 5000  # messages a subscription may queue: 5 s of one 1 kHz topic
WALL_PERIODIC = (c.DIAGNOSTICS,)  # reports on a wall-clock timer: they never fall quiet, so they do not count
LATE_TAIL_QUIET = 2.0  # [s] quiet spell that ends the drain after a run that ended with samples still missing
PER_SAMPLE = (*c.SENSOR_TOPICS, c.COMMAND, c.THRUST)  # one message per control sample, stamped with it


def cdr_stamp_ns(data: bytes) -> int:
    """header.stamp of a serialized message whose first field is a std_msgs/Header (every stamped type and
    JointState): int32 sec, uint32 nanosec right after the 4-byte CDR encapsulation header."""
    sec, nsec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, 4)
    return sec * 1_000_000_000 + nsec


class RunEnd:
    """Whether everything of a run that ended is in: the plant's final metrics (done > 0: t and the number of
    samples) and, on every per-sample topic recorded, the last sample's stamp. Messages of one writer arrive in
    order (reliable), so the last stamp stands for all before it."""

    def __init__(self, topics) -> None:
        self.last: dict[str, int] = {t: -1 for t in topics if t in PER_SAMPLE}
        self.final_ns: int | None = None  # stamp of the run's last sample, once the final metrics are in

    def seen(self, topic: str, data: bytes) -> None:
        if topic in self.last:
            self.last[topic] = max(self.last[topic], cdr_stamp_ns(data))
        elif topic == c.PLANT_METRICS:
            from rclpy.serialization import deserialize_message
            from sensor_msgs.msg import JointState

            values = dict(zip(*((msg := deserialize_message(data, JointState)).name, msg.position)))
            samples = int(values.get("samples", 0))
            if values.get("done", 0.0) > 0.0 and samples > 0:
                t_ns = cdr_stamp_ns(data)
                self.final_ns = t_ns - t_ns // samples  # (samples - 1) periods: the last sample's stamp

    def complete(self, publishing: set[str]) -> bool:
        """The run ended and every per-sample topic with a publisher reached its last sample (half a period of
        rounding allowed)."""
        return self.final_ns is not None and all(
            stamp >= self.final_ns - 1_000 for topic, stamp in self.last.items() if topic in publishing)




def message_class(type_name: str):
    """geometry_msgs/msg/WrenchStamped -> the rclpy message class."""
    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def rosbag2_qos(qos: QoSProfile) -> dict:
    """A QoS profile (a contract's, or one a publisher offers) as rosbag2 offered_qos_profiles entry."""
    return rosbag2.qos_profile(qos.history.name, qos.depth, qos.reliability.name, qos.durability.name,
                             qos.liveliness.name, qos.deadline.nanoseconds, qos.lifespan.nanoseconds,
                             qos.liveliness_lease_duration.nanoseconds)


def offered_entries(name: str, offered: list[QoSProfile]) -> list[dict]:
    """offered_qos_profiles of a topic: one entry per publisher, as discovery reports it. Discovery does not carry
    the history (ros2 bag records "unknown", depth 0); for a contract topic the contract's history and depth
    are filled in, since its publishers use the contract's profile."""
    entries = [rosbag2_qos(q) for q in offered]
    spec = c.TOPICS.get(name)
    for entry in entries:
        if spec is not None and entry["history"] == "unknown":
            entry["history"], entry["depth"] = spec.qos.history.name.lower(), int(spec.qos.depth)
    return entries


def reader_qos(offered: list[QoSProfile]) -> QoSProfile:
    """A subscription every publisher of a topic matches: reliable only if all offer reliable, transient local
    only if all do, with a deep history: messages wait in the reader's queue while the recorder is busy (CPU
    contention, compressing a chunk) instead of being pushed out by newer ones (depth takes no part in
    matching)."""
    reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
    latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max([READER_DEPTH, *(q.depth for q in offered)]),
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def check_topic_names(names: list[str]) -> None:
    """BagError for a name that is not a valid absolute ROS 2 topic name."""
    from rclpy.validate_full_topic_name import validate_full_topic_name

    for name in names:
        try:
            validate_full_topic_name(name)
        except Exception as exc:
            raise rosbag2.BagError(f"invalid topic name '{name}': {' '.join(str(exc).split())[:160]} "
                                   "(a topic is an absolute name such as /riser/command or /rosout)") from None


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__("recorder")
        bag = self.declare_parameter("bag", "").value
        topics = list(self.declare_parameter("topics", [""]).value)
        exclude = list(self.declare_parameter("exclude", [""]).value)
        params_file = self.declare_parameter("params_file", "").value
        self.duration = float(self.declare_parameter("duration", 0.0).value)
        flush_period = float(self.declare_parameter("flush_period", 0.5).value)
        self.ready_timeout = float(self.declare_parameter("ready_timeout", 10.0).value)
        self.record_all = bool(self.declare_parameter("all", False).value)
        self.expect_reports = {n for n in self.declare_parameter("expect_reports", [""]).value if n}
        self.reported: set[str] = set()  # the status names of the /diagnostics messages written
        topics, exclude = [t for t in topics if t], [t for t in exclude if t]
        try:
            if not bag:
                raise rosbag2.BagError("parameter bag (the bag folder to create) is required")
            if not 0 < flush_period <= 1.0:
                raise rosbag2.BagError(f"flush_period must be in (0, 1] s, got {flush_period}")
            if params_file and not Path(params_file).is_file():
                raise rosbag2.BagError(f"params_file {params_file} does not exist")
            if topics and self.record_all:
                raise rosbag2.BagError("give topics or all, not both")
            check_topic_names([*topics, *exclude])
            # with `all` nothing is waited for at start: every topic is taken as it is discovered
            self.wanted = [] if self.record_all else [t for t in (topics or DEFAULT_TOPICS) if t not in exclude]
            if not self.wanted and not self.record_all:
                raise rosbag2.BagError("no topic left to record after exclude")
            custom = {"riser_params": rosbag2.PARAMS_FILE} if params_file else {}
            self.writer = rosbag2.BagWriter(Path(bag), custom_data=custom)
        except (rosbag2.BagError, OSError) as exc:
            self.get_logger().fatal(str(exc))
            raise SystemExit(2) from exc
        if params_file:
            shutil.copyfile(params_file, Path(bag) / rosbag2.PARAMS_FILE)
        self.exclude = set(exclude)
        self.subs: dict[str, object] = {}
        self.channels: dict[str, int] = {}
        self.run_end = RunEnd(self.wanted)
        self.unrecordable: set[str] = set()
        self.gate = c.PLANT_STATE if c.PLANT_STATE in self.wanted else None
        self.last_rx = time.monotonic()
        self.create_timer(flush_period, self.writer.flush)
        self.started = time.monotonic()
        self.ready_timer = self.create_timer(0.02, self.check_ready)
        self.discovery_timer = self.create_timer(0.5, self.discover)
        self.window = dg.Window()
        self.diag = dg.Diagnostics(self, hardware_id=f"bag {bag}", extra=self.diag_values)
        what = "every topic of the graph" if self.record_all else f"{len(self.wanted)} topics"
        self.get_logger().info(f"recording {what} into {bag}")

    def discover(self, names: Optional[list[str]] = None) -> None:
        """Subscribe to every wanted topic (every topic, with `all`) that has a publisher and no subscription yet;
        the gate topic only once check_ready allows it."""
        graph = dict(self.get_topic_names_and_types())
        candidates = names if names is not None else (sorted(graph) if self.record_all else self.wanted)
        for name in candidates:
            if name in self.subs or name in self.unrecordable or name in self.exclude or name not in graph:
                continue
            if name == self.gate and not self.ready_timer.is_canceled() and names is None:
                continue
            infos = self.get_publishers_info_by_topic(name)
            if infos:
                self.subscribe(name, graph[name][0], [i.qos_profile for i in infos])

    def subscribe(self, name: str, msgtype: str, offered: list[QoSProfile]) -> None:
        """A channel with the publishers' offered QoS, and a raw subscription writing every message with its
        receive wall time."""
        try:
            cls = message_class(msgtype)
            cid = self.writer.add_topic(name, msgtype, offered_entries(name, offered))
        except (ImportError, AttributeError, ValueError, rosbag2.BagError) as exc:
            self.unrecordable.add(name)
            self.get_logger().warn(f"{name} ({msgtype}) cannot be recorded: {exc}")
            self.diag.raise_level(dg.WARN, f"{name} not recorded: type {msgtype} unknown here")
            return
        self.channels[name] = cid
        write, clock = self.writer.write, time.time_ns
        track = self.run_end.seen if name in self.run_end.last or name == c.PLANT_METRICS else None
        if name == c.DIAGNOSTICS and self.expect_reports:
            track = self.note_report
        periodic = name in WALL_PERIODIC

        def on_message(data: bytes) -> None:
            write(cid, clock(), data)
            if not periodic:
                self.last_rx = time.monotonic()
            if track is not None:
                track(name, data)

        self.subs[name] = self.create_subscription(cls, name, on_message, reader_qos(offered), raw=True)

    def check_ready(self) -> None:
        """Subscribe to the gate topic once every other wanted topic has a publisher (and a subscription), then
        announce readiness."""
        self.discover([n for n in self.wanted if n != self.gate])
        waiting = [n for n in self.wanted if n != self.gate and n not in self.subs and n not in self.unrecordable]
        timed_out = time.monotonic() - self.started > self.ready_timeout
        if waiting and not timed_out:
            return
        if self.gate is not None and self.gate not in self.subs:
            self.discover([self.gate])
            if self.gate not in self.subs and not timed_out:
                return
        if waiting:
            self.get_logger().warn(f"no publisher yet for {', '.join(waiting)}: recording anyway")
            self.diag.raise_level(dg.WARN, f"no publisher for {', '.join(waiting)} at start")
        self.ready_timer.cancel()
        print("recorder: ready", flush=True)

    def diag_values(self) -> dict:
        """Per-report values: messages written (in all and per topic) and the write rate."""
        self.window.advance()
        total = self.writer.count
        return {"messages": total, "message_rate_hz": round(self.window.rate("messages", total), 3),
                "recording": "ready" if self.ready_timer.is_canceled() else "waiting for publishers",
                **{f"messages {t.name}": t.count for t in self.writer.topics.values()}}

    def publishing(self) -> set[str]:
        """The recorded topics that have a publisher now."""
        return {n for n, sub in self.subs.items() if sub.get_publisher_count() > 0}

    def note_report(self, name: str, data: bytes) -> None:
        """The status names of a /diagnostics message written to the bag (only while some expected ones are
        missing: one small message a second per node is deserialised)."""
        if self.expect_reports - self.reported:
            from diagnostic_msgs.msg import DiagnosticArray
            from rclpy.serialization import deserialize_message

            self.reported.update(s.name for s in deserialize_message(data, DiagnosticArray).status)

    @property
    def reports_missing(self) -> list[str]:
        """The nodes of `expect_reports` that are in the graph and have no /diagnostics status in the bag yet (a
        node that is gone, or was never started, is not waited for)."""
        missing = self.expect_reports - self.reported
        return sorted(missing & set(self.get_node_names())) if missing else []

    def drained(self, quiet: float) -> bool:
        """Nothing more to wait for: nothing but the wall-clock reports arrived for `quiet` s (since the stop at
        the earliest), the bag has a report of every node of `expect_reports`, and, after a run that ended, the
        last sample of every per-sample topic is in (else the quiet spell must be LATE_TAIL_QUIET s)."""
        if self.reports_missing:
            return False
        publishing = self.publishing()
        # a run that ended but whose last samples are still on their way (a loaded machine) is given longer; once
        # they are in, the quiet spell takes what was published with them (the final profile, faults report)
        ended_incomplete = self.run_end.final_ns is not None and not self.run_end.complete(publishing)
        wait = max(quiet, LATE_TAIL_QUIET) if ended_incomplete else quiet
        return time.monotonic() - self.last_rx >= wait

    @property
    def over(self) -> bool:
        return self.duration > 0 and time.monotonic() - self.started >= self.duration


def main(args=None, drain: float = 0.3, drain_max: float = 5.0) -> int:
    """Record until SIGINT/SIGTERM (or `duration`), drain what is in flight, close the bag."""

    def record(node: RecorderNode) -> int:
        executor = make_executor()
        executor.add_node(node)
        while running() and not node.over:
            executor.spin_once(timeout_sec=0.1)
        stopped = time.monotonic()
        end = stopped + drain_max
        before, quiet = node.writer.count, False
        node.last_rx = max(node.last_rx, time.monotonic())  # the quiet spell is counted from the stop on
        while time.monotonic() < end and not (quiet := node.drained(drain)):
            executor.spin_once(timeout_sec=0.02)
        # how far behind the recorder was when it was stopped: what it still took, and whether the drain ended
        # on a quiet spell or on its bound (then what was still in flight is not in the bag)
        why = "quiet" if quiet else f"its {drain_max:g} s bound"
        node.get_logger().info(f"stopped: {node.writer.count - before} messages taken in "
                               f"{time.monotonic() - stopped:.2f} s of drain, ended by {why}")
        if not node.run_end.complete(node.publishing()) and node.run_end.final_ns is not None:
            missing = [t for t, st in node.run_end.last.items() if st < node.run_end.final_ns - 1_000]
            node.get_logger().warn(f"bag closed before the last sample of {', '.join(missing)} came in")
        if unreported := node.reports_missing:
            node.get_logger().warn(f"bag closed without a /diagnostics report of {', '.join(unreported)}")
        executor.shutdown()
        node.writer.close()
        counts = ", ".join(f"{t.name} {t.count}" for t in node.writer.topics.values())
        node.get_logger().info(f"bag closed: {counts}")
        return 0

    return run_node(RecorderNode, args, record, cli=True)


if __name__ == "__main__":
    raise SystemExit(main())
