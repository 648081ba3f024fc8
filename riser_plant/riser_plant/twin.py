"""`riser-twin`: plant, backlash_actuator and controller composed in one process, one context, one executor.

    riser-twin --ros-args --params-file params.yaml [-p key:=value ...]

rclpy has no component container, so composition here is: one rclpy context, the three node objects of the
three-process graph (the same classes, names, topics, QoS and parameters: riser_plant.hil.NODES), one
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

import importlib
import os
import sys
import time

# node name -> class in the module riser-hil runs it from (riser_plant.hil.NODES)
CLASSES = {"plant": "PlantNode", "backlash_actuator": "BacklashActuatorNode", "controller": "ControllerNode"}
READY = "twin: nodes ready"


def twin_command(param_file) -> list[str]:
    """The command line riser-hil --composed starts: riser-twin with the run's parameter file."""
    return [sys.executable, "-m", "riser_plant.twin", "--ros-args", "--params-file", str(param_file)]


def process_start() -> float:
    """When this process started, on the time.monotonic() clock (from /proc/self/stat, 10 ms resolution): so a
    start-up figure includes the interpreter's start and every import."""
    with open("/proc/self/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    started_since_boot = int(fields[19]) / os.sysconf("SC_CLK_TCK")  # field 22 of proc(5): starttime
    age = time.clock_gettime(time.CLOCK_BOOTTIME) - started_since_boot
    return time.monotonic() - age


def node_table() -> list[tuple[str, type, dict]]:
    """(name, node class, extra parameters) in riser-hil's start order; the graph of riser_plant.hil.NODES."""
    from riser_plant.hil import NODES

    return [(name, getattr(importlib.import_module(module), CLASSES[name]), extra)
            for name, (module, extra) in NODES.items()]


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


def fast_copy(msg):
    """A deep copy of a rosidl message without its __init__ (which costs ~15 us for a WrenchStamped): every
    slot copied, nested messages recursively, sequences and arrays copied. Equal (==) to the original."""
    cls = type(msg)
    new = cls.__new__(cls)
    for slot in cls.__slots__:
        value = getattr(msg, slot)
        if hasattr(value, "get_fields_and_field_types"):
            value = fast_copy(value)
        elif isinstance(value, list):
            value = [fast_copy(v) if hasattr(v, "get_fields_and_field_types") else v for v in value]
        elif hasattr(value, "copy"):  # array.array has no .copy, numpy arrays do
            value = value.copy()
        elif type(value).__name__ == "array":
            value = type(value)(value.typecode, value)
        setattr(new, slot, value)
    return new


def stamp_of_cdr(data: bytes) -> int:
    """The ns stamp of a serialised control-loop message: every routed type starts with a builtin Time
    (std_msgs/Header's stamp, or rosgraph_msgs/Clock's clock) right after the 4-byte CDR encapsulation."""
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


_STAMP = __import__("struct").Struct("<iI")  # little-endian CDR (the encapsulation rmw_fastrtps writes)


class LocalBus:
    """In-process hand-off between the composed nodes, with every message still published on the wire.

    rclpy has no intra-process path: a message between two nodes of one process is serialised, delivered by
    DDS and deserialised into a new Python message (~70 us for a WrenchStamped here; the bench measures it),
    five times per sample plus /clock. For each topic that a composed node publishes and another composed
    node subscribes (the sensors, command, thrust, /clock), the bus wraps the publisher: publish() still
    publishes on the wire (recorders, monitors and any node in another process see exactly the same
    messages), and in addition queues a copy (fast_copy, ~5 us) for each in-process subscription; the
    plant's spin loop delivers the queue in order (drain). The in-process subscriptions stay in the graph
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
            if sub.topic_name in published and not sub.raw:
                self.routes.setdefault(sub.topic_name, []).append((node, sub, sub.callback))
                self.expected[id(sub)] = deque()
                sub.callback = self._from_wire(sub, sub.callback)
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
        targets_expected = [(expected[id(sub)], callback) for _, sub, callback in targets]

        def publish(msg) -> None:
            if lifecycle and not pub.is_activated:
                wire_publish(msg)  # it refuses (and says so), as without the bus
                return
            ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec if hasattr(msg, "header") else \
                msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
            for stamps, callback in targets_expected:
                stamps.append(ns)
                queue.append((callback, fast_copy(msg)))
            self.outstanding += len(targets_expected)
            wire_publish(msg)

        return publish

    def _from_wire(self, sub, callback):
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
            callback(deserialize_message(data, msg_type))  # from another process

        return on_raw

    def drain(self, limit: int = 64) -> int:
        """Deliver queued messages in order (and what those callbacks publish in turn), at most `limit`, so that
        the executor runs between; returns how often the executor should then be polled without blocking (the
        wire copies still to take and drop, at least 1), or 0 if nothing was queued (then it may block)."""
        queue = self.queue
        if not queue:
            return 0
        n = 0
        while queue and n < limit:
            callback, msg = queue.popleft()
            callback(msg)
            n += 1
        self.delivered += n
        return max(1, self.outstanding)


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

    from riser_msgs_py.node_utils import settle_garbage

    # join the DDS graph first: participant discovery then runs while the imports (numpy, numba, the core) do
    rclpy.init(args=sys.argv if args is None else args)
    table = node_table()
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
