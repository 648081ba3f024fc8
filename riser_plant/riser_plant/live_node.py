# PYTHON_ARGCOMPLETE_OK
"""`riser-live`: watch the running graph in Foxglove: a Foxglove WebSocket server (Foxglove SDK) of every topic.

    riser-live [--ros-args -p port:=8765 -p host:=127.0.0.1 -p max_rate_hz:=50.0
               -p rates:="['/riser/profile=0', ...]" -p queue_depth:=64 -p params_file:=RUN/params.yaml
               -p scheduling:=idle]
    riser-hil ... --live [PORT] [--live-host HOST]

Every topic the graph has (found every `discovery_period` s, /rosout and /diagnostics included) becomes one
Foxglove channel with its ros2msg schema (the ROS 2 Jazzy definition from rosbags' type store) and cdr
encoding; while a client subscribes to a channel (and always for the server time's topic) the node subscribes
to its topic raw (rclpy `raw=True`) and forwards the serialized bytes as they came: nothing is deserialised or
serialised again on the way, and a topic nobody watches is not even delivered to this process. The server time
is the plant's simulation time, read from /riser/plant/state (the output rate) where the graph has it, else
from /clock (every sample); the run's parameter file is served read-only (Foxglove's Parameters panel shows
it; a set is refused).

It must never disturb the rig. Once it listens, its threads run in the lowest CPU class (SCHED_IDLE;
`scheduling:=normal` keeps the ordinary one): on a machine the rig keeps busy the bridge waits, and loses frames,
rather than delaying a node.
The subscription callback does three cheap things and returns: decimate (at most `max_rate_hz` messages a
second per topic, `rates` overrides per topic, 0 = all), skip topics no client subscribes to, and append to a
bounded per-topic queue (full: the oldest frame is dropped and counted).
A sender thread empties the queues into the SDK, whose per-client backlog is bounded as well (a slow client
loses its oldest data; a client that does not read its control messages is disconnected). Counts of frames
forwarded, decimated and dropped are on /diagnostics. The port is bound to 127.0.0.1 unless `host` says
otherwise (the socket has no authentication: expose it only on a trusted network).
"""
from __future__ import annotations

import argparse
import signal
import struct
import subprocess
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional
from collections.abc import Sequence

DEFAULT_PORT = 8765
DEFAULT_HOST = "127.0.0.1"
# the bridge's CPU class: "idle" (SCHED_IDLE, the default: it runs only on CPU time the rig's nodes do not want,
# so on a loaded machine it loses frames, never the rig a sample) or "normal" (the ordinary class, like the nodes)
SCHEDULING = ("idle", "normal")
READY = "riser-live: listening on"


def parse_rates(entries: Sequence[str]) -> dict[str, float]:
    """['/riser/profile=0', '/riser/command=100'] -> {topic: Hz}; ValueError names the bad entry."""
    rates = {}
    for entry in entries:
        if not entry:
            continue
        topic, sep, value = entry.rpartition("=")
        try:
            hz = float(value)
        except ValueError:
            hz = -1.0
        if not sep or not topic.startswith("/") or not hz >= 0:
            raise ValueError(f"rates entry '{entry}': expected /topic=HZ with HZ >= 0 (0: every message)")
        rates[topic] = hz
    return rates


def clock_ns(cdr: bytes) -> Optional[int]:
    """The time of a serialized rosgraph_msgs/Clock, or the header stamp of a serialized stamped message (CDR:
    4-byte encapsulation, then int32 sec, uint32 nanosec: a Clock's first field and a Header's)."""
    if len(cdr) < 12:
        return None
    sec, nsec = struct.unpack_from("<iI" if cdr[1] == 1 else ">iI", cdr, 4)
    return sec * 1_000_000_000 + nsec


def flat_parameters(tree: dict, prefix: str = "") -> dict[str, object]:
    """A ROS 2 parameter file's nested ros__parameters as {dotted.name: value}."""
    out: dict[str, object] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flat_parameters(value, name + "."))
        else:
            out[name] = value
    return out


def read_parameters(path: str) -> dict[str, object]:
    """Every parameter of a ROS 2 parameter file (all node sections merged, `/**` first)."""
    from riser_core.yamlio import safe_load

    if not path:
        return {}
    doc = safe_load(Path(path).read_text()) or {}
    out: dict[str, object] = {}
    for section in doc.values():
        if isinstance(section, dict) and isinstance(section.get("ros__parameters"), dict):
            out.update(flat_parameters(section["ros__parameters"]))
    return out


@dataclass
class Forward:
    """One graph topic forwarded to one Foxglove channel: decimation, a bounded queue, counters."""

    topic: str
    msgtype: str
    channel: object  # foxglove.Channel
    period_ns: int  # minimum time between two forwarded frames (0: every frame)
    queue: deque = field(default_factory=deque)
    depth: int = 64
    next_ns: int = 0
    forwarded: int = 0
    decimated: int = 0
    dropped: int = 0
    received: int = 0


class LiveBridge:
    """The ROS-free part: queues filled by the subscription callbacks, emptied by one sender thread."""

    def __init__(self) -> None:
        self.forwards: dict[str, Forward] = {}
        self.wake = threading.Event()
        self.stopping = False
        self.thread = threading.Thread(target=self._send, name="riser-live-sender", daemon=True)
        self.lock = threading.Lock()

    def start(self) -> None:
        self.thread.start()

    def offer(self, fw: Forward, data: bytes) -> None:
        """Called for every received message: O(1), never blocks."""
        fw.received += 1
        now = time.monotonic_ns()
        if now < fw.next_ns:
            fw.decimated += 1
            return
        if not fw.channel.has_sinks():  # type: ignore[attr-defined]
            return
        fw.next_ns = now + fw.period_ns
        if len(fw.queue) >= fw.depth:
            fw.queue.popleft()
            fw.dropped += 1
        fw.queue.append((time.time_ns(), data))
        self.wake.set()

    def _send(self) -> None:
        while not self.stopping:
            self.wake.wait(0.2)
            self.wake.clear()
            for fw in list(self.forwards.values()):
                while fw.queue:
                    try:
                        log_ns, data = fw.queue.popleft()
                    except IndexError:
                        break
                    fw.channel.log(data, log_time=log_ns)  # type: ignore[attr-defined]
                    fw.forwarded += 1

    def stop(self) -> None:
        self.stopping = True
        self.wake.set()
        if self.thread.is_alive():
            self.thread.join(timeout=2.0)


def make_node():
    """The rclpy node (imported here so the helpers above stay importable without ROS)."""
    import foxglove
    from foxglove.websocket import Capability, Parameter, ServerListener
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from riser_msgs_py import contract as c
    from riser_msgs_py import diagnostics as dg
    from riser_plant.bagtools.recorder_node import message_class
    from riser_plant.bringup.rt_tuning import idle_scheduling, scheduling_of
    from riser_plant.rosbag2 import typestore

    class ReadOnlyParameters(ServerListener):
        """Foxglove's Parameters panel: the run's parameters, read-only."""

        def __init__(self, values: dict[str, object], node) -> None:
            self.values, self.node = values, node

        def on_get_parameters(self, client, param_names, request_id=None):
            names = param_names or list(self.values)
            return [Parameter(n, value=self.values[n]) for n in names if n in self.values]

        def on_set_parameters(self, client, parameters, request_id=None):
            self.node.refused_sets += 1
            return [Parameter(p.name, value=self.values[p.name]) for p in parameters if p.name in self.values]

        def on_subscribe(self, client, channel):
            self.node.subscriptions_open += 1

        def on_unsubscribe(self, client, channel):
            self.node.subscriptions_open -= 1

    class LiveNode(Node):
        def __init__(self) -> None:
            super().__init__("live")
            self.port = int(self.declare_parameter("port", DEFAULT_PORT).value)
            self.host = str(self.declare_parameter("host", DEFAULT_HOST).value)
            self.max_rate = float(self.declare_parameter("max_rate_hz", 50.0).value)
            rates = list(self.declare_parameter("rates", [""]).value)
            self.depth = int(self.declare_parameter("queue_depth", 64).value)
            params_file = str(self.declare_parameter("params_file", "").value)
            period = float(self.declare_parameter("discovery_period", 1.0).value)
            scheduling = str(self.declare_parameter("scheduling", "idle").value)
            try:
                if scheduling not in SCHEDULING:
                    raise ValueError(f"scheduling must be one of {', '.join(SCHEDULING)}, got '{scheduling}'")
                if not 0 <= self.port <= 65535:
                    raise ValueError(f"port must be in 0..65535 (0: any free port), got {self.port}")
                if not self.max_rate >= 0:
                    raise ValueError(f"max_rate_hz must be >= 0 (0: every message), got {self.max_rate}")
                if self.depth < 1:
                    raise ValueError(f"queue_depth must be >= 1, got {self.depth}")
                self.rates = parse_rates(rates)
                values = read_parameters(params_file)
            except (ValueError, OSError) as exc:
                self.get_logger().fatal(str(exc))
                raise SystemExit(2) from exc
            self.refused_sets = 0
            self.subscriptions_open = 0
            self.bridge = LiveBridge()
            self.subs: dict[str, object] = {}  # topic -> its ROS subscription, while a client watches it
            self.wiring: dict[str, tuple] = {}  # topic -> (message class, QoS) of its subscription
            self.skipped: set[str] = set()
            self.last_time_ns = 0
            self.time_source = c.CLOCK  # the topic the server time is read from (time_topic, per follow_clients)
            try:
                self.server = foxglove.start_server(
                    name="riser-live", host=self.host, port=self.port,
                    capabilities=[Capability.Time, Capability.Parameters],
                    server_listener=ReadOnlyParameters(values, self), supported_encodings=["cdr"])
            except Exception as exc:
                self.get_logger().fatal(f"cannot listen on {self.host}:{self.port}: {exc}")
                raise SystemExit(2) from exc
            self.bridge.start()
            self.window = dg.Window()
            self.diag = dg.Diagnostics(self, hardware_id=f"ws://{self.host}:{self.server.port}", extra=self.diag_values)
            self.discover()
            self.create_timer(period, self.discover)
            self.create_timer(0.2, self.follow_clients)
            # started in the ordinary class (riser-hil waits for the bridge to listen, on a busy machine too);
            # from here on every thread, and every thread they start, in the one chosen
            if scheduling == "idle":
                idle_scheduling()
            self.scheduling = scheduling_of(0)[0]
            print(f"{READY} ws://{self.host}:{self.server.port}", flush=True)

        def rate_of(self, topic: str) -> float:
            return self.rates.get(topic, self.max_rate)

        def discover(self) -> None:
            """A channel and a raw subscription for every topic with a publisher that has none yet."""
            ts = typestore()
            for topic, types in self.get_topic_names_and_types():
                if topic in self.bridge.forwards or topic in self.skipped:
                    continue
                infos = self.get_publishers_info_by_topic(topic)
                if not infos:
                    continue
                msgtype = types[0]
                if msgtype not in ts.fielddefs:
                    self.get_logger().warn(f"{topic}: type {msgtype} has no known definition: not forwarded")
                    self.skipped.add(topic)
                    continue
                try:
                    cls = message_class(msgtype)
                except (ImportError, AttributeError):
                    self.get_logger().warn(f"{topic}: type {msgtype} is not installed here: not forwarded")
                    self.skipped.add(topic)
                    continue
                msgdef, _ = ts.generate_msgdef(msgtype, ros_version=2)
                channel = foxglove.Channel(topic, message_encoding="cdr",
                                           schema=foxglove.Schema(name=msgtype, encoding="ros2msg", data=msgdef.encode()))
                hz = self.rate_of(topic)
                fw = Forward(topic, msgtype, channel, int(1e9 / hz) if hz > 0 else 0, deque(), self.depth)
                self.bridge.forwards[topic] = fw
                qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE
                                 if all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
                                 else ReliabilityPolicy.BEST_EFFORT,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL
                                 if all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
                                 else DurabilityPolicy.VOLATILE)
                self.wiring[topic] = (cls, qos)
            self.follow_clients()

        def time_topic(self) -> str:
            """Where the server time comes from: the plant's state (its simulation time at the output rate) where
            the graph has it, else /clock (every sample: 1,000 messages a second into this process at 1 kHz)."""
            return c.PLANT_STATE if c.PLANT_STATE in self.bridge.forwards else c.CLOCK

        def follow_clients(self) -> None:
            """A ROS subscription only for the channels a client subscribes to (and the server time's topic): a
            topic nobody watches costs the rig nothing, not even its delivery to this process."""
            offer = self.bridge.offer
            time_topic = self.time_source = self.time_topic()
            for topic, fw in self.bridge.forwards.items():
                wanted = topic == time_topic or fw.channel.has_sinks()  # type: ignore[attr-defined]
                if wanted and topic not in self.subs:
                    cls, qos = self.wiring[topic]
                    if topic in (c.CLOCK, c.PLANT_STATE):
                        def on_message(data: bytes, fw=fw, offer=offer) -> None:
                            if fw.topic == self.time_source:
                                self.server_time(data)
                            offer(fw, data)
                    else:
                        def on_message(data: bytes, fw=fw, offer=offer) -> None:
                            offer(fw, data)
                    self.subs[topic] = self.create_subscription(cls, topic, on_message, qos, raw=True)
                elif not wanted and topic in self.subs:
                    self.destroy_subscription(self.subs.pop(topic))  # type: ignore[arg-type]

        def server_time(self, data: bytes) -> None:
            """The plant's simulation time (a Clock's time or a stamped message's header stamp: the same first
            eight bytes after the encapsulation) as the server time, at most 50 times a second of wall time."""
            now = time.monotonic_ns()
            if now - self.last_time_ns >= 20_000_000:
                t = clock_ns(data)
                if t is not None:
                    self.server.broadcast_time(t)
                    self.last_time_ns = now

        def diag_values(self) -> dict:
            fws = list(self.bridge.forwards.values())
            dropped = sum(f.dropped for f in fws)
            self.window.advance()
            if self.window.rate("dropped", dropped) > 0:
                self.diag.raise_level(dg.WARN, "frames dropped: a client does not keep up")
            return {"channels": len(fws), "client_subscriptions": self.subscriptions_open,
                    "ros_subscriptions": len(self.subs),
                    "forwarded": sum(f.forwarded for f in fws), "decimated": sum(f.decimated for f in fws),
                    "dropped": dropped, "parameter_sets_refused": self.refused_sets,
                    "max_rate_hz": self.max_rate, "scheduling": self.scheduling,
                    **{f"dropped {f.topic}": f.dropped for f in fws if f.dropped}}

        def destroy_node(self) -> None:
            self.bridge.stop()
            self.server.stop()
            super().destroy_node()

    return LiveNode()


def main(args=None) -> int:
    """Serve until Ctrl-C / SIGTERM; status 2 for a bad parameter or a port in use."""
    from riser_msgs_py.node_utils import run_node

    return run_node(make_node, args, cli=True)


# ---- riser-hil --live: the bridge as a child process of the launcher ----

def add_live_args(parser: argparse.ArgumentParser) -> None:
    """riser-hil's --live [PORT] and --live-host."""
    parser.add_argument("--live", nargs="?", type=int, const=DEFAULT_PORT, default=None, metavar="PORT",
                        help=f"also serve the run to Foxglove on ws://HOST:PORT (default port {DEFAULT_PORT}; "
                             "0: any free port; docs/live_view.md)")
    parser.add_argument("--live-host", default=DEFAULT_HOST, metavar="HOST",
                        help=f"address --live binds to (default {DEFAULT_HOST}; 0.0.0.0: every interface)")
    parser.add_argument("--live-scheduling", choices=SCHEDULING, default=SCHEDULING[0],
                        help="CPU class of the --live bridge: idle (default; SCHED_IDLE: only CPU time the rig's "
                             "nodes do not want, so a busy machine costs frames, never samples) or normal")


def layout_topics(layout: dict) -> set[str]:
    """Every topic a Foxglove layout (its parsed JSON) reads: message paths, 3-D topics, log and diagnostics panels."""
    topics: set[str] = set()
    for config in layout["configById"].values():
        for path in config.get("paths", []):
            topics.add(path["value"].split(".", 1)[0])
        topics.update(config.get("topics", {}))
        if "topicToRender" in config:
            topics.add(config["topicToRender"])
    return topics


def listening_url(log: Path) -> Optional[str]:
    """The ws://... address riser-live printed in its log (READY line), or None while it has not yet."""
    if log.is_file():
        for line in log.read_text(errors="replace").splitlines():
            if line.startswith(READY):
                return line.split()[-1]
    return None


class LiveProcess:
    """The riser-live child of riser-hil; only this process is ever signalled."""

    def __init__(self, proc: subprocess.Popen, log: Path) -> None:
        self.proc, self.log = proc, log

    def url(self, timeout: float = 30.0) -> Optional[str]:
        """ws://... once the server listens; None if the process died or the wait ran out."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if (url := listening_url(self.log)) is not None:
                return url
            if self.proc.poll() is not None:
                return None
            time.sleep(0.05)
        return None

    def stop(self, grace: float = 5.0) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=5)


def start_live(args: argparse.Namespace, log_dir: Path, env: dict, param_file: Path) -> Optional[LiveProcess]:
    """Start riser-live for riser-hil --live (None without --live); returns once it listens (or says why not)."""
    from riser_core.errors import RiserError

    if getattr(args, "live", None) is None:
        return None
    log = Path(log_dir) / "live.log"
    cmd = [sys.executable, "-m", "riser_plant.live_node", "--ros-args", "-p", f"port:={int(args.live)}",
           "-p", f"host:={args.live_host}", "-p", f"params_file:={param_file}",
           "-p", f"scheduling:={args.live_scheduling}"]
    with open(log, "w") as fh:
        proc = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env)
    live = LiveProcess(proc, log)
    url = live.url()
    if url is None:
        live.stop()
        lines = log.read_text(errors="replace").strip().splitlines()
        raise RiserError(f"--live: the bridge did not start: {lines[-1] if lines else 'no output'} (see {log})")
    print(f"riser-hil: live view on {url} (Foxglove: open connection, Foxglove WebSocket)", file=sys.stderr, flush=True)
    return live


if __name__ == "__main__":
    raise SystemExit(main())
