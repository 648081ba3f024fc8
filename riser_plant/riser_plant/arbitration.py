"""Command arbitration at the actuator seam: only the configured command source moves the thruster.

A second publisher on /riser/command (a stray `ros2 topic pub`, a bag replayed into the live graph, a second
controller) must never move a real thruster. rclpy 7.1.6's MessageInfo carries no publisher GID (and the
EventsExecutor cannot deliver MessageInfo at all: SystemError), so a command cannot be attributed to the
endpoint that wrote it. What is available, and how it is used:

  * the DDS match count of the actuator's own subscription (`get_publisher_count`, ~6 us): exactly the
    writers that can deliver to it. Checked at every command; a change triggers a graph check at once, so a
    new writer is seen no later than its first message (DDS drops data from writers it has not matched).
  * the ROS graph (`get_publishers_info_by_topic`: node name, namespace, endpoint GID of every publisher),
    checked on that change and on a wall-time timer (10 Hz while holding or a writer is unnamed, else
    1 Hz): an endpoint of a node other than `hil.command_source` (default `controller`, relative to the
    actuator's namespace) is *foreign*. A writer
    the graph cannot name yet (node names travel separately, on ros_discovery_info, and may come a little
    later than the endpoint) counts as foreign when it is not alone; a lone unnamed writer is taken
    provisionally as the source (at start-up that is the controller, and holding it there would make a
    lockstep run depend on discovery timing).
  * the source named in the command: the controller writes its node name in header.frame_id.

Policy. A command whose frame_id is not the source is refused: not applied, not answered (it is not
ours; answering would put its stamp on /riser/thrust). While a foreign publisher is present, every other
command is *held*: answered with the thrust in force, never applied, and it does not feed the watchdog,
so after hil.watchdog_timeout the watchdog takes the thrust to zero as it does for silence. A held
answer is only given to a stamp within HORIZON_S of the actuator's clock (simulation time under
use_sim_time), so a spoofer cannot plant a far-future stamp on /riser/thrust. Once the foreign publishers
have left the graph, the source's next command is applied. Each foreign publisher is counted and logged
(ERROR) once; the condition is held at ERROR on /diagnostics (self.diag.hold) until it leaves.

What this does not protect against: a node that takes the source's name (`-r __node:=controller`), or a
crashed source's endpoint lingering until its DDS lease expires beside its restart (both are the same name:
two endpoints of the source are reported as WARN, not held); anything that needs authentication
(DDS Security, which the Fast DDS build on PyPI does not include).
"""
from __future__ import annotations

from collections.abc import Callable

from rclpy.clock import Clock, ClockType

from riser_msgs_py import contract as c
from riser_msgs_py.diagnostics import ERROR, WARN

ACCEPT, HOLD, REFUSE = "accept", "hold", "refuse"
UNKNOWN_NAME = "_NODE_NAME_UNKNOWN_"  # rmw's node name of an endpoint whose node is not known yet
GRAPH_PERIOD_S = 0.1  # wall-time graph check (a foreign publisher that leaves is seen within this)
HORIZON_S = 1.0  # a held answer goes only to stamps at most this far ahead of the actuator's clock


def qualified(namespace: str, name: str) -> str:
    """/ns/name of a node (namespace '/' gives /name)."""
    return f"{namespace.rstrip('/')}/{name}"


class CommandArbiter:
    """Decides, per command, ACCEPT (apply), HOLD (answer with the thrust in force) or REFUSE (drop).

    `source` is a node name (relative to `node`'s namespace) or a fully qualified /ns/name; "" turns
    arbitration off (any publisher is obeyed: for driver conformance tests that publish commands themselves)."""

    def __init__(self, node, source: str, diag=None) -> None:
        self.node = node
        self.diag = diag
        self.enabled = bool(source)
        self.source = source if source.startswith("/") else qualified(node.get_namespace(), source)
        self.frame = self.source.rsplit("/", 1)[-1]  # what the source writes in header.frame_id
        self.foreign: dict[str, str] = {}  # endpoint GID (hex) -> /ns/name of a foreign publisher present now
        self.unattributed = 0  # matched writers the graph does not (yet) name
        self.source_endpoints = 0
        self.seen: dict[str, str] = {}  # foreign GIDs ever seen (each counted once) -> the name last logged
        self.intrusions = 0
        self.refused = 0
        self.held = 0
        self.matched = -1  # the subscription's DDS match count at the last graph check
        self._sub = None
        self._refused_frames: set[str] = set()
        self._ticks = 0
        if self.enabled:
            node.create_timer(GRAPH_PERIOD_S, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))

    @property
    def holding(self) -> bool:
        """A foreign publisher is present, or an unnamed one beside another writer (a lone unnamed writer is
        provisionally the source: at start-up the graph names the controller after its first commands)."""
        return bool(self.foreign) or (self.unattributed > 0 and self.source_endpoints + self.unattributed > 1)

    def _matched(self) -> int:
        """DDS match count of the node's /riser/command subscription (-1: none); found again after a cleanup
        destroyed it (the lifecycle node creates a new one on configure)."""
        try:
            return self._sub.get_publisher_count()  # type: ignore[union-attr]
        except Exception:  # None yet, or destroyed (InvalidHandle)
            self._sub = next((s for s in self.node.subscriptions if s.topic_name == c.COMMAND), None)
            return -1 if self._sub is None else self._sub.get_publisher_count()

    def _tick(self) -> None:
        """The graph query costs 0.2-0.9 ms (in the actuator's thread): at 10 Hz while something is unsettled
        (holding, an unnamed writer, a match count changed), else once a second."""
        self._ticks += 1
        if self.holding or self.unattributed or self._ticks % 10 == 0 or self._matched() != self.matched:
            self.check_graph()

    def check_graph(self) -> None:
        """Who publishes /riser/command now: update the foreign set, report arrivals and departures."""
        if not self.node.context.ok():  # shutting down (SIGINT): the timer may still fire once
            return
        was = self.holding
        self.matched = self._matched()
        foreign, sources, unnamed = {}, 0, 0
        for info in self.node.get_publishers_info_by_topic(c.COMMAND):
            name = qualified(info.node_namespace, info.node_name)
            if name == self.source:
                sources += 1
            elif info.node_name == UNKNOWN_NAME:
                unnamed += 1  # the graph has the endpoint but not yet its node (ros_discovery_info comes later)
            else:
                foreign[bytes(info.endpoint_gid).hex()] = name
        self.foreign, self.source_endpoints = foreign, sources
        self.unattributed = unnamed + max(0, self.matched - sources - len(foreign) - unnamed)
        for gid, name in foreign.items():
            known = self.seen.get(gid)
            if known == name:
                continue
            if known is None:
                self.intrusions += 1
            self.seen[gid] = name  # logged again once the graph names a publisher it first saw unnamed
            self.node.get_logger().error(
                f"arbitration: a second publisher on {c.COMMAND}: node '{name}' (not the command source "
                f"'{self.source}'): no command moves the thruster until it leaves")
        if self.holding:
            who = sorted(set(foreign.values())) + ([f"{self.unattributed} unnamed"] if self.unattributed else [])
            text = f"arbitration: foreign publisher(s) on {c.COMMAND}: {', '.join(who)}: thrust held"
            if self.diag is not None:
                self.diag.hold("arbitration", ERROR, text)
        elif was:
            self.node.get_logger().info(f"arbitration: foreign publishers left: commands from '{self.source}' "
                                        "move the thruster again")
        if not self.holding and self.diag is not None:
            if sources > 1:
                self.diag.hold("arbitration", WARN, f"arbitration: {sources} publishers named '{self.source}'")
            else:
                self.diag.release("arbitration")
        self.report()

    def admit(self, msg, answer_held: Callable[[int], None]) -> bool:
        """True: apply this command. Otherwise it was refused, or held (answer_held(stamp ns) was called)."""
        if not self.enabled:
            return True
        if self._matched() != self.matched:  # a writer came or went: look before obeying
            self.check_graph()
        frame = msg.header.frame_id
        if frame != self.frame:
            self.refused += 1
            if frame not in self._refused_frames:
                self._refused_frames.add(frame)
                self.node.get_logger().error(f"arbitration: refused a command from '{frame}' (frame_id); only "
                                             f"'{self.frame}' moves the thruster")
            if self.diag is not None:
                self.diag.raise_level(ERROR, f"arbitration: refused commands from '{frame}'")
                self.diag.set("arbitration.refused", self.refused)
            return False
        if self.holding:
            self.held += 1
            ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            if ns <= self.node.get_clock().now().nanoseconds + int(HORIZON_S * 1e9):
                answer_held(ns)
            if self.diag is not None:
                self.diag.set("arbitration.held", self.held)
            return False
        return True

    def report(self) -> None:
        if self.diag is None:
            return
        self.diag.set("arbitration.source", self.source)
        self.diag.set("arbitration.foreign", ", ".join(sorted(set(self.foreign.values()))) or "none")
        for key in ("intrusions", "refused", "held", "unattributed", "source_endpoints"):
            self.diag.set(f"arbitration.{key}", getattr(self, key))
