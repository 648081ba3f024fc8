"""riser-live seen by a client nobody here wrote: Foxglove's npm FoxgloveClient (@foxglove/ws-protocol) connects to
`riser-hil --live`, lists the channels, subscribes, and decodes every message with @foxglove/rosmsg2-serialization
against the schemas the server advertised; the values must be those a recorder of the same run wrote (same
stamps). A second client stops reading its socket and is then killed: the rig must not notice.

The npm packages are the ones locked in tests/js/package-lock.json, installed with `npm ci` into the venv
(.venv/js; `make test` does it first, this module does it if it is missing). ROS domain 206."""
from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from bag_helpers import VENV_BIN, ros_env
from riser_msgs_py import contract as c
from riser_plant import rosbag2
from riser_plant.live_node import READY, clock_ns, flat_parameters, layout_topics, listening_url, parse_rates

REPO = Path(__file__).resolve().parents[2]
JS = REPO / "tests" / "js"
DURATION = 12.0  # simulated = wall seconds of the realtime run (riser-hil's defaults: 100 Hz)
CLIENT_SECONDS = 5.0


def npm_modules() -> Path:
    """node_modules of tests/js's lock, installed by `npm ci` into <venv>/js (again only when the lock changed)."""
    target = Path(sys.prefix) / "js"  # the venv
    lock = (JS / "package-lock.json").read_bytes()
    stamp = target / ".lock"
    if stamp.is_file() and stamp.read_bytes() == lock and (target / "node_modules").is_dir():
        return target / "node_modules"
    npm = shutil.which("npm")
    assert npm, "npm is not on PATH: the live-view test needs Node.js and npm (the machine set-up installs them)"
    target.mkdir(parents=True, exist_ok=True)
    for name in ("package.json", "package-lock.json"):
        shutil.copyfile(JS / name, target / name)
    proc = subprocess.run([npm, "ci", "--ignore-scripts", "--no-audit", "--no-fund", "--cache", str(target / ".npm")],
                          cwd=target, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"npm ci of tests/js failed: {proc.stderr[-2000:]}"
    stamp.write_bytes(lock)
    return target / "node_modules"


def client_command(url: str, seconds: float, *extra: str) -> list[str]:
    node = shutil.which("node")
    assert node, "node is not on PATH: the live-view test needs Node.js"
    return [node, str(JS / "live_client.cjs"), url, str(seconds), *extra]


def wait_for_url(log: Path, proc: subprocess.Popen, timeout: float = 90.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if (url := listening_url(log)) is not None:
            return url
        assert proc.poll() is None, f"riser-hil ended before the bridge listened (status {proc.returncode})"
        time.sleep(0.05)
    raise AssertionError(f"riser-live did not print '{READY}' in {log} within {timeout} s")


def wait_for_progress(err: Path, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    """Until riser-hil reports simulated time past 0 (its progress lines: `simulated T / D s, ...`)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for line in err.read_text(errors="replace").splitlines():
            words = line.split()
            if len(words) > 1 and words[0] == "simulated" and float(words[1]) > 0.0:
                return
        assert proc.poll() is None, f"riser-hil ended before its loop ran (status {proc.returncode})"
        time.sleep(0.05)
    raise AssertionError(f"riser-hil reported no simulated time past 0 in {err} within {timeout} s")


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    """A realtime 100 Hz riser-hil run with --live and --record; one decoding client, one stalled then killed."""
    modules = npm_modules()
    tmp = tmp_path_factory.mktemp("live")
    out, env = tmp / "run", ros_env(206, tmp)
    node_env = {**env, "NODE_PATH": str(modules)}
    with open(tmp / "hil.err", "w") as err:
        hil = subprocess.Popen([str(VENV_BIN / "riser-hil"), "--mode", "realtime", "--duration", str(DURATION),
                                "--out", str(out), "--no-figures", "--record", str(out / "bag"), "--live", "0",
                                "--live-scheduling", "normal"],
                               cwd=tmp, env=env, stdout=subprocess.DEVNULL, stderr=err, stdin=subprocess.DEVNULL)
    stalled = None
    try:
        url = wait_for_url(out / "logs" / "live.log", hil)
        # the clients watch a window of wall time: open it once the loop runs (riser-hil's first progress line
        # past t = 0), not when the bridge listens (the graph may still be starting, longer on a loaded machine)
        wait_for_progress(tmp / "hil.err", hil)
        with open(tmp / "stalled.jsonl", "w") as fh:
            stalled = subprocess.Popen(client_command(url, 600, "stall"), env=node_env, stdout=fh,
                                       stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        client = subprocess.run(client_command(url, CLIENT_SECONDS), env=node_env, capture_output=True, text=True,
                                timeout=120)
        stalled.kill()  # the stalled client vanishes without closing its connection
        stalled.wait(timeout=10)
        status = hil.wait(timeout=300)
    finally:
        for proc in (stalled, hil):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait(timeout=10)
    assert status == 0, (tmp / "hil.err").read_text()
    assert client.returncode == 0, client.stderr
    lines = [json.loads(line) for line in client.stdout.splitlines()]
    stalled_lines = [json.loads(line) for line in (tmp / "stalled.jsonl").read_text().splitlines() if line.startswith("{")]
    return {"out": out, "bag": rosbag2.open_bag(out / "bag"), "lines": lines, "stalled": stalled_lines}


def of_kind(lines: list[dict], kind: str) -> list[dict]:
    return [x for x in lines if x["kind"] == kind]


def stamp(msg: dict) -> int:
    t = msg["header"]["stamp"]
    return int(t["sec"]) * 1_000_000_000 + int(t["nanosec"])


def test_the_client_lists_every_topic_with_its_ros2msg_schema_and_cdr(live_run):
    bag, lines = live_run["bag"], live_run["lines"]
    (info,) = of_kind(lines, "serverInfo")
    assert info["name"] == "riser-live" and {"time", "parameters"} <= set(info["capabilities"])
    channels = {c["topic"]: c for c in of_kind(lines, "channel")}
    assert set(bag.topics) <= set(channels), set(bag.topics) - set(channels)  # the contract's, /clock, /diagnostics
    assert "/rosout" in channels
    ts = rosbag2.typestore()
    for topic, ch in channels.items():
        assert ch["encoding"] == "cdr" and ch["schemaEncoding"] == "ros2msg", topic
        assert ch["schema"] == ts.generate_msgdef(ch["schemaName"], ros_version=2)[0], topic
        if topic in bag.topics:
            assert ch["schemaName"] == bag.topics[topic].msgtype, topic
    assert not of_kind(lines, "schemaError")


def by_stamp(bag: rosbag2.Bag, topic: str) -> dict[int, object]:
    return {rosbag2.stamp_ns(m): m for _, m in bag.decoded(topic)}


VALUES = {  # what the client decoded -> what the recorder recorded, per topic
    "/riser/command": (lambda m: m["wrench"]["force"]["x"], lambda m: m.wrench.force.x),
    "/riser/thrust": (lambda m: m["wrench"]["force"]["x"], lambda m: m.wrench.force.x),
    "/riser/sensors/displacement": (lambda m: m["point"]["x"], lambda m: m.point.x),
    "/riser/sensors/slope": (lambda m: m["vector"]["x"], lambda m: m.vector.x),
    "/riser/sensors/shear": (lambda m: [m["vector"]["x"], m["vector"]["y"]], lambda m: [m.vector.x, m.vector.y]),
    "/riser/plant/state": (lambda m: (m["name"], m["position"]), lambda m: (list(m.name), list(m.position))),
    "/riser/controller/state": (lambda m: (m["name"], m["position"]), lambda m: (list(m.name), list(m.position))),
    "/riser/profile": (lambda m: [(p["pose"]["position"]["x"], p["pose"]["position"]["z"]) for p in m["poses"]],
                       lambda m: [(p.pose.position.x, p.pose.position.z) for p in m.poses]),
}


@pytest.mark.parametrize("topic", sorted(VALUES))
def test_decoded_values_are_the_recorded_ones_at_the_same_stamps(live_run, topic):
    bag, lines = live_run["bag"], live_run["lines"]
    recorded = by_stamp(bag, topic)
    got = [x["msg"] for x in of_kind(lines, "message") if x["topic"] == topic]
    assert len(got) >= 10, f"only {len(got)} {topic} messages reached the client in {CLIENT_SECONDS} s"
    live_value, bag_value = VALUES[topic]
    for msg in got:
        assert stamp(msg) in recorded, f"{topic}: stamp {stamp(msg)} is not in the recorded bag " \
                                       f"({len(recorded)} recorded, {min(recorded)} .. {max(recorded)})"
        assert live_value(msg) == bag_value(recorded[stamp(msg)]), topic
    stamps = [stamp(m) for m in got]
    assert stamps == sorted(stamps), f"{topic}: stamps out of order"


def test_server_time_is_the_plants_clock(live_run):
    """Server time = the plant's sample instants k * 10 ms (/clock is volatile, so a recorder matched after the
    first samples misses those: most, not all, must be in the bag too)."""
    bag, lines = live_run["bag"], live_run["lines"]
    clock = {rosbag2.stamp_ns(m) for _, m in bag.decoded("/clock")}
    times = [int(x["timestamp"]) for x in of_kind(lines, "time")]
    instants = {k * 10_000_000 for k in range(round(DURATION / 0.01) + 1)}
    assert len(times) >= 10 and set(times) <= instants and times == sorted(times), times
    assert len(set(times) & clock) >= 0.5 * len(set(times)), sorted(set(times) - clock)
    assert max(times) - min(times) >= 1e9  # it advanced with the run (simulated ns, not the wall clock)


def test_parameters_are_the_runs_and_read_only(live_run):
    lines, out = live_run["lines"], live_run["out"]
    doc = yaml.safe_load((out / "params.yaml").read_text())
    expected = flat_parameters(doc["/**"]["ros__parameters"])
    answers = {x["id"]: {p["name"]: p.get("value") for p in x["parameters"]} for x in of_kind(lines, "parameters")}
    served = answers["all"]
    assert set(served) == set(expected)
    for name, value in expected.items():
        if isinstance(value, float) and math.isfinite(value) or isinstance(value, (int, str, bool)):
            assert served[name] == value, name
    (name, value), = answers["set"].items()  # the client asked to change it: the server answers the value in force
    assert value == expected[name]


def test_a_stalled_then_vanished_client_does_not_disturb_the_rig(live_run):
    """The stalled client subscribed to everything and read nothing; the run still has every sample, the
    decoding client kept receiving to its end, and the bridge kept reporting on /diagnostics."""
    bag, lines, stalled = live_run["bag"], live_run["lines"], live_run["stalled"]
    assert of_kind(stalled, "stalled"), "the stalled client never subscribed"
    got = [stamp(x["msg"]) for x in of_kind(lines, "message") if x["topic"] == "/riser/command"]
    # in simulated time, against the server time the same client saw (a loaded machine runs the realtime graph
    # slower than the wall clock, so a wall-clock window holds fewer simulated seconds): commands kept coming
    # to within half a second of the last server time, over most of the span the client watched
    times = [int(x["timestamp"]) for x in of_kind(lines, "time")]
    assert max(got) >= max(times) - 0.5e9, f"the decoding client stopped receiving early ({max(got)} < {max(times)})"
    assert max(got) - min(got) >= 0.5 * (max(times) - min(times)), "the decoding client started receiving late"
    n = round(DURATION / 0.01)
    assert sorted({rosbag2.stamp_ns(m) for _, m in bag.decoded("/riser/command")}) == [k * 10_000_000 for k in range(n)]
    reports = [s for _, m in bag.decoded("/diagnostics") for s in m.status if s.name == "live"]
    assert len(reports) >= 3, "the bridge's /diagnostics reports are missing from the recorded run"
    last = {kv.key: kv.value for kv in reports[-1].values}
    assert int(last["forwarded"]) > 0 and int(last["decimated"]) > 0 and "dropped" in last  # 100 Hz topics, 50 Hz cap
    # --live-scheduling normal reached the bridge (read back from the kernel): the suite's other tests keep both
    # cores busy, and a bridge on SCHED_IDLE would then forward next to nothing in the client's five seconds
    assert last["scheduling"] == "SCHED_OTHER", last
    # both clients gone: the bridge holds a ROS subscription for /clock only (a topic nobody watches costs nothing)
    assert int(last["client_subscriptions"]) == 0 and int(last["ros_subscriptions"]) == 1, last
    assert max(int(dict((kv.key, kv.value) for kv in r.values)["ros_subscriptions"]) for r in reports) > 10


def test_the_bridge_runs_every_thread_on_sched_idle_by_default(tmp_path):
    """riser-live with its defaults, beside no graph: once it listens, every thread of the process (rclpy's, the
    DDS participant's, the WebSocket server's, the sender) is in the lowest CPU class."""
    log = tmp_path / "live.log"
    with open(log, "w") as fh:
        live = subprocess.Popen([sys.executable, "-m", "riser_plant.live_node", "--ros-args", "-p", "port:=0"],
                                env=ros_env(206, tmp_path), stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    try:
        wait_for_url(log, live, timeout=120.0)
        policies = {}
        for tid in os.listdir(f"/proc/{live.pid}/task"):
            try:
                policies[tid] = os.sched_getscheduler(int(tid))
            except ProcessLookupError:  # a thread that ended meanwhile
                pass
        assert len(policies) > 4 and set(policies.values()) == {os.SCHED_IDLE}, policies
    finally:
        end_idle_process(live)


def end_idle_process(proc: subprocess.Popen) -> None:
    """SIGKILL a process whose threads run SCHED_IDLE and wait for its end. A killed task still has to be scheduled
    to exit, in its own CPU class: with both cores busy (the suite and one busy process) an idle-class process
    was not gone 10 s after SIGKILL. So its threads are put back to SCHED_OTHER first where this process may do
    that (root, or an RLIMIT_NICE that allows nice 0), and the wait is bounded generously either way."""
    if proc.poll() is not None:
        return
    with contextlib.suppress(OSError):
        for tid in os.listdir(f"/proc/{proc.pid}/task"):
            with contextlib.suppress(OSError):
                os.sched_setscheduler(int(tid), os.SCHED_OTHER, os.sched_param(0))
    proc.kill()
    try:
        proc.wait(timeout=120)
    except subprocess.TimeoutExpired:
        raise AssertionError(f"riser-live (pid {proc.pid}, SCHED_IDLE) had not ended 120 s after SIGKILL") from None


def test_small_pieces():
    """The parsers the node relies on, against hand-made inputs."""
    assert parse_rates(["/riser/profile=0", "/a/b=12.5", ""]) == {"/riser/profile": 0.0, "/a/b": 12.5}
    for bad in ("/riser/profile", "riser=3", "/x=-1", "/x=fast"):
        with pytest.raises(ValueError, match="expected /topic=HZ"):
            parse_rates([bad])
    ts = rosbag2.typestore()
    Clock, Time = ts.types["rosgraph_msgs/msg/Clock"], ts.types["builtin_interfaces/msg/Time"]
    data = bytes(ts.serialize_cdr(Clock(clock=Time(sec=12, nanosec=345_000_000)), "rosgraph_msgs/msg/Clock"))
    assert clock_ns(data) == 12_345_000_000 and clock_ns(b"\x00\x01") is None


def test_the_shipped_layout_reads_topics_the_live_socket_and_the_bags_have(live_run):
    """bags/foxglove_layout.json works on both sources: every topic it shows is advertised live and recorded
    (the estimated profile only where an estimator publishes it)."""
    layout = json.loads((REPO / "bags" / "foxglove_layout.json").read_text())
    wanted = layout_topics(layout) - {"/riser/estimate/profile"}
    channels = {c["topic"] for c in of_kind(live_run["lines"], "channel")}
    assert "/riser/profile" in wanted and wanted <= channels, wanted - channels
    assert wanted - {"/rosout"} <= set(live_run["bag"].topics), wanted - set(live_run["bag"].topics)
    # only topics at the output or report rate: a browser on this layout takes no per-sample topic out of the
    # rig (at 1 kHz each one is 1,000 deliveries a second into the bridge)
    per_sample = {*c.SENSOR_TOPICS, c.COMMAND, c.THRUST, c.CLOCK}
    assert not wanted & per_sample, wanted & per_sample
