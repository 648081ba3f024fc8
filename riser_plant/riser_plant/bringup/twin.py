# PYTHON_ARGCOMPLETE_OK
"""`riser-twin`: plant, backlash_actuator and controller composed in one process, one context, one executor.

    riser-twin --ros-args --params-file params.yaml [-p key:=value ...]

rclpy has no component container, so composition here is: one rclpy context, the three node objects of the
three-process graph (the same classes, names, topics, QoS and parameters: riser_plant.graph), one
executor (EventsExecutor where it works, as every node uses), and the plant's own spin loop
(plant_node.spin_plant) driving it, so that realtime pacing is the plant's, as in its own process. Every
topic is still published through the middleware: a recorder, riser-hil's monitor or `ros2 topic echo` in
another process see the same messages as from the three-process graph.

The --ros-args apply to all three nodes (a parameter file's `/**` section, `-p`), as `ros2 run` of each
node with the same arguments would; a node-specific section (`plant:` / `controller:` ...) or
`-p plant:key:=value` reaches one node only. Do not remap `__node`: it would rename all three.
The per-node extras of riser-hil (the actuator's use_sim_time) are applied as in riser-hil.
Messages between the three nodes are also handed over in-process (LocalBus); RISER_LOCAL_BUS=0 turns that
off (every message then goes through DDS only, for comparisons).
"""
from __future__ import annotations

import copy
import importlib
import os
import sys
import time

from riser_plant.graph import GRAPH

READY = "twin: nodes ready"


TWIN_MODULE = "riser_plant.bringup.twin"


def twin_command(param_file) -> list[str]:
    """The command line riser-hil --composed starts: riser-twin with the run's parameter file."""
    return [sys.executable, "-m", TWIN_MODULE, "--ros-args", "--params-file", str(param_file)]


def process_start() -> float:
    """When this process started, on the time.monotonic() clock (from /proc/self/stat, 10 ms resolution): so a
    start-up figure includes the interpreter's start and every import."""
    with open("/proc/self/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    started_since_boot = int(fields[19]) / os.sysconf("SC_CLK_TCK")  # field 22 of proc(5): starttime
    age = time.clock_gettime(time.CLOCK_BOOTTIME) - started_since_boot
    return time.monotonic() - age


def node_table() -> list[tuple[str, type, dict]]:
    """(name, node class, extra parameters) in riser-hil's start order: the graph of riser_plant.graph."""
    return [(n.name, getattr(importlib.import_module(n.module), n.cls), n.extra) for n in GRAPH]


def build_nodes(context=None, table=None) -> list:
    """The three nodes, constructed in riser-hil's order in `context` (None: the default context)."""
    from rclpy.parameter import Parameter

    nodes = []
    try:
        for name, cls, extra in table or node_table():
            overrides = [Parameter(key, value=value) for key, value in extra.items()]
            kwargs = {"context": context} if context is not None else {}
            nodes.append(cls(name, parameter_overrides=overrides, **kwargs))
    except BaseException:
        for node in nodes:
            node.destroy_node()
        raise
    return nodes


def _plan(cls) -> tuple:
    """How to copy a rosidl message class: (class, ((slot, plan of a nested message or None, is a sequence), ...))."""
    sample = cls()
    plan = []
    for slot in cls.__slots__:
        value = getattr(sample, slot)
        nested = _plan(type(value)) if hasattr(value, "get_fields_and_field_types") else None
        plan.append((slot, nested, not isinstance(value, (str, bytes, int, float, bool)) and nested is None))
    return cls, tuple(plan)


_PLANS: dict = {}


def _copy(plan: tuple, msg):
    cls, slots = plan
    new = cls.__new__(cls)
    for slot, nested, other in slots:
        value = getattr(msg, slot)
        if nested is not None:
            value = _copy(nested, value)
        elif other:  # sequences, arrays: copied whole
            value = copy.deepcopy(value)
        setattr(new, slot, value)
    return new


def fast_copy(msg):
    """A deep copy of a rosidl message without its __init__ (~15 us for a WrenchStamped): every slot copied,
    nested messages recursively (each class's slot plan is worked out once). Equal (==) to the original."""
    plan = _PLANS.get(type(msg))
    if plan is None:
        plan = _PLANS[type(msg)] = _plan(type(msg))
    return _copy(plan, msg)


# the struct encoders of the control-loop types (checked against rclpy's serialisation at first use)
from riser_msgs_py.wire import ENCODERS, encoder_for, stamp_of_cdr  # noqa: E402,F401


class LocalBus:
    """In-process hand-off between the composed nodes, with every message still published on the wire.

    rclpy has no intra-process path: a message between two nodes of one process is serialised, delivered by
    DDS and deserialised into a new Python message (~70 us for a WrenchStamped here; the bench measures it),
    five times per sample plus /clock. For each topic that a composed node publishes and another composed
    node subscribes (the sensors, command, thrust, /clock), the bus wraps the publisher: publish() still
    publishes on the wire (recorders, monitors and any node in another process see exactly the same
    messages), and in addition queues a copy (fast_copy, a few us) for each in-process subscription; the
    plant's spin loop delivers the queue in order (drain). The wire copy of the four control-loop types is
    serialised by a struct encoder (ENCODERS, checked byte for byte against rclpy's serialisation at start)
    and published as bytes, which skips rclpy's Python-to-C message conversion. The in-process subscriptions stay in the graph
    with their topic, type and QoS; their DDS copy of a message the bus already delivered is taken raw
    (never deserialised) and dropped, recognised by the stamp it carries: each subscription keeps the stamps
    the bus delivered to it in publication order, DDS delivers one publisher's messages in that order, so a
    copy that matches a later stamp means the ones before it were lost by the subscription's history (the
    /clock subscription of use_sim_time keeps only the last: best effort, depth 1) and they are forgotten.
    A message from another process (a stamp not expected) is deserialised and delivered as before.
    """

    def __init__(self, nodes: list) -> None:
        from collections import deque

        self.queue: deque = deque()
        self.expected: dict[int, deque] = {}  # id(subscription) -> stamps [ns] of the DDS copies to drop, in order
        self.routes: dict[str, list] = {}  # topic -> [(node, subscription, original callback)]
        subs = [(node, sub) for node in nodes for sub in node.subscriptions]
        pubs = [(node, pub) for node in nodes for pub in node.publishers]
        published = {pub.topic_name for _, pub in pubs}
        for node, sub in subs:
            # a raw subscription of riser_msgs_py.wire (sub.decode) takes bytes: it is handed the encoded message
            wants_bytes = getattr(sub, "decode", None) is not None
            if sub.topic_name in published and (wants_bytes or not sub.raw):
                self.routes.setdefault(sub.topic_name, []).append((node, sub, sub.callback, wants_bytes))
                self.expected[id(sub)] = deque()
                sub.callback = self._from_wire(sub, sub.callback, wants_bytes)
                sub.raw = True  # read by the executor at each take (rclpy 7.1.6: both executors)
        for node, pub in pubs:
            targets = [r for r in self.routes.get(pub.topic_name, []) if r[0] is not node]
            if targets:
                pub.publish = self._publisher(pub, pub.publish, targets)
        self.delivered = 0
        self.dropped = 0
        self.outstanding = 0  # DDS copies expected and not yet taken

    def _publisher(self, pub, wire_publish, targets):
        expected, queue = self.expected, self.queue
        lifecycle = hasattr(pub, "is_activated")
        encode = encoder_for(pub.msg_type)
        if encode is None and any(wants_bytes for *_, wants_bytes in targets):
            from rclpy.serialization import serialize_message as encode
        targets_expected = [(expected[id(sub)], callback, wants_bytes) for _, sub, callback, wants_bytes in targets]

        def publish(msg) -> None:
            if lifecycle and not pub.is_activated:
                wire_publish(msg)  # it refuses (and says so), as without the bus
                return
            ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec if hasattr(msg, "header") else \
                msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
            data = None if encode is None else encode(msg)
            for stamps, callback, wants_bytes in targets_expected:
                stamps.append(ns)
                queue.append((callback, data if wants_bytes else fast_copy(msg)))
            self.outstanding += len(targets_expected)
            wire_publish(msg if data is None else data)

        return publish

    def _from_wire(self, sub, callback, wants_bytes: bool = False):
        from rclpy.serialization import deserialize_message

        stamps, msg_type = self.expected[id(sub)], sub.msg_type

        def on_raw(data: bytes) -> None:
            ns = stamp_of_cdr(data)
            if ns in stamps:  # the wire copy of a message the bus delivered in this process
                while True:
                    self.outstanding -= 1
                    if stamps.popleft() == ns:
                        break  # the ones before it were lost on the wire (their subscription's history)
                self.dropped += 1
                return
            callback(data if wants_bytes else deserialize_message(data, msg_type))  # from another process

        return on_raw

    def drain(self, limit: int = 64) -> bool:
        """Deliver queued messages in order (and what those callbacks publish in turn), at most `limit` (about ten
        lockstep samples), so that the executor runs between; True if any was delivered: then the executor is
        polled once without blocking, which takes every wire copy that is ready (an EventsExecutor spin_once
        runs every ready event; each call costs tens of microseconds even when idle, so one per batch)."""
        queue = self.queue
        if not queue:
            return False
        n = 0
        while queue and n < limit:
            callback, msg = queue.popleft()
            callback(msg)
            n += 1
        self.delivered += n
        return True


def spin_composed(nodes: list, local: bool = True) -> None:
    """One executor for all three nodes, driven by the plant's loop (realtime: it wakes at each sample
    instant); `local`: hand messages between them in-process too (LocalBus)."""
    from riser_msgs_py.node_utils import make_executor
    from riser_plant.plant_node import PlantNode, spin_plant

    executor = make_executor()
    for node in nodes:
        executor.add_node(node)
    plant = next(n for n in nodes if isinstance(n, PlantNode))
    bus = LocalBus(nodes) if local else None
    try:
        spin_plant(plant, executor, drain=bus.drain if bus is not None else None)
    finally:
        executor.shutdown()


def main(args=None) -> int:
    t_start = time.monotonic()
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from riser_msgs_py.node_utils import init_or_exit, node_cli, settle_garbage

    # join the DDS graph first: participant discovery then runs while the imports (numpy, numba, the core) do
    init_or_exit(node_cli(list(sys.argv if args is None else args), "riser-twin: plant, actuator and controller "
                          "composed in one process"), prog="riser-twin")
    table = node_table()
    from riser_msgs_py import wire

    wire.check_all()  # the struct codecs' checks before the first node, not between the three constructions
    nodes: list = []
    try:
        nodes = build_nodes(table=table)
        settle_garbage()
        nodes[0].get_logger().info(f"{READY}: {', '.join(n.get_name() for n in nodes)} in one process "
                                   f"({time.monotonic() - t_start:.2f} s after start)")
        spin_composed(nodes, local=os.environ.get("RISER_LOCAL_BUS", "1") != "0")
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except SystemExit as exc:  # a node refusing its parameters (startup: exit 2)
        return int(exc.code or 0)
    finally:
        for node in reversed(nodes):
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    raise SystemExit(main())
