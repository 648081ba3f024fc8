"""Bags: riser-hil --record, riser-bag record/info/play/export/recover, replay regression, the reference bag.

Every test runs real processes on its own ROS domain (160..169). The recorded riser-hil run (3 s lockstep,
adaptive_inverse_sd at 1 kHz) is shared by the tests of this module."""
from __future__ import annotations

import json
import math
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from bag_helpers import VENV_BIN, distinct, ros_env, ros_node, start, stop, wait_for_text
from riser_plant import rosbag2
from riser_core.runs.outputs import read_trace

REPO = Path(__file__).resolve().parents[2]
REFERENCE = REPO / "bags" / "paper_lockstep_3s"
SENSORS = ("/riser/sensors/displacement", "/riser/sensors/slope", "/riser/sensors/shear")
# every contract topic that has a publisher in this run (/riser/estimate/profile has one only with an estimator:
# a topic nobody publishes is not in the bag, as with ros2 bag record), and the nodes' /parameter_events
ALL = (*SENSORS, "/riser/command", "/riser/thrust", "/riser/profile", "/riser/plant/state",
       "/riser/controller/state", "/riser/plant/metrics", "/riser/faults", "/clock", "/diagnostics", "/parameter_events")


def riser_bag(*args: str, env: dict | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([str(VENV_BIN / "riser-bag"), *args], capture_output=True, text=True, env=env,
                          timeout=timeout)


def commands(bag: rosbag2.Bag) -> list[tuple[int, float]]:
    return [(rosbag2.stamp_ns(m), m.wrench.force.x) for _, m in bag.decoded("/riser/command")]


@pytest.fixture(scope="module")
def hil_run(tmp_path_factory):
    """A 3 s lockstep riser-hil run recorded with --record: (run dir, bag)."""
    tmp = tmp_path_factory.mktemp("hil")
    out = tmp / "run"
    proc = subprocess.run([str(VENV_BIN / "riser-hil"), "--mode", "lockstep", "--controller", "adaptive_inverse_sd",
                           "--control-period", "0.001", "--duration", "3", "--out", str(out), "--no-figures",
                           "--record", str(out / "bag")], cwd=tmp, env=ros_env(160, tmp), capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return out, rosbag2.open_bag(out / "bag")


def test_hil_record_has_every_message(hil_run):
    out, bag = hil_run
    assert bag.complete, bag.problem
    assert set(bag.topics) == set(ALL)
    samples = 3000
    for topic in (*SENSORS, "/riser/command", "/riser/thrust"):
        stamps = [rosbag2.stamp_ns(m) for _, m in bag.decoded(topic)]
        assert sorted(set(stamps)) == [k * 1_000_000 for k in range(samples)], topic  # every sample, from 0 on
    # one thrust per command (re-sent samples are answered again), and what riser-hil received is in the bag
    assert bag.topics["/riser/thrust"].count == bag.topics["/riser/command"].count
    trace = read_trace(out / "trace.csv")
    state = {rosbag2.stamp_ns(m) / 1e9: dict(zip(m.name, m.position)) for _, m in bag.decoded("/riser/plant/state")}
    assert sorted(state) == list(trace["t"])
    assert [state[t]["p_tip"] for t in trace["t"]] == list(trace["p_tip"])
    assert (bag.params_file is not None and bag.custom_data.get("riser_params") == rosbag2.PARAMS_FILE
            and bag.params_file.read_text() == (out / "params.yaml").read_text())
    # riser-hil told its recorder which contract topics this run's nodes do not publish (no estimator: no
    # estimated profile), so it waited for none of them before letting the plant start
    log = (out / "logs" / "recorder.log").read_text()
    assert "no publisher yet" not in log, log


def test_independent_reader_reads_the_hil_bag_message_for_message(hil_run):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    _, bag = hil_run
    ours = list(bag.messages())
    with AnyReader([bag.folder], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        theirs = [(con.topic, ts, bytes(raw)) for con, ts, raw in reader.messages()]
        assert {c.topic: c.msgtype for c in reader.connections} == {t.name: t.msgtype for t in bag.topics.values()}
        for con, _, raw in reader.messages(connections=[c for c in reader.connections if c.topic == "/riser/profile"]):
            msg = reader.deserialize(raw, con.msgtype)
            assert len(msg.poses) == 21 and msg.poses[0].pose.position.z == -1000.0
    assert sorted(theirs, key=lambda m: m[1]) == sorted(((t, ns, bytes(d)) for t, ns, d in ours), key=lambda m: m[1])
    from mcap.reader import make_reader

    with open(bag.file, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary.statistics.message_count == bag.count
    assert {ci.compression for ci in summary.chunk_indexes} == {"zstd"}


def test_replay_into_a_fresh_controller_reproduces_the_commands(hil_run, tmp_path):
    out, bag = hil_run
    env = ros_env(161, tmp_path)
    ctrl = start([str(VENV_BIN / "controller"), "--ros-args", "--params-file", str(out / "params.yaml")], env,
                 tmp_path / "controller.log")
    from geometry_msgs.msg import WrenchStamped

    from riser_msgs_py import contract as c
    from riser_msgs_py import convert as cv

    got = []
    try:
        with ros_node(161, tmp_path) as (node, spin):
            node.create_subscription(WrenchStamped, c.COMMAND, lambda m: got.append(cv.read_wrench(m)), 10000)
            assert spin(60, lambda: node.count_publishers(c.COMMAND) > 0)
            player = start([str(VENV_BIN / "riser-bag"), "play", str(bag.folder), "--topics", *SENSORS], env,
                           tmp_path / "player.log")
            expected = commands(bag)
            # counted by stamp: a stamp answered twice (below) must not stand in for the last answer still to come
            stamps = len({ns for ns, _ in expected})
            answered = lambda: len({ns for ns, _ in got})  # noqa: E731
            spin(120, lambda: answered() >= stamps or player.poll() is not None)
            # the controller answers the replayed burst at its own pace (27 of 3000 still to come 2 s after the
            # player ended, with one core busy elsewhere): wait for the answers, not for a time
            spin(60, lambda: answered() >= stamps)
            # the player ends by itself once everything was acknowledged: a SIGINT now would land in its clean-up
            spin(60, lambda: player.poll() is not None)
            assert stop(player) == 0, (tmp_path / "player.log").read_text()
    finally:
        stop(ctrl)
    # every recorded command, in order, stamps and values bit for bit. A stamp may come a second time, in the bag or
    # in the replay, only ever with the same command: a sample the plant re-sent (no thrust within
    # hil.resend_timeout of wall time, a stall) is in the bag twice and answered twice; a reliable reader may be
    # handed a sample twice (Fast DDS under load, test_record_topics.py). Seen: the bag with t = 1.742 s twice (a
    # re-send), and a replay with stamp 0 answered twice against a bag with it once, both with one core busy.
    answers, recorded = distinct(got, "the replay"), distinct(expected, "the bag")
    assert len(answers) == len(recorded), (len(answers), len(recorded), len(got), len(expected))
    assert answers == recorded  # stamps and values, bit for bit


def publish_commands(node, spin, count: int, period: float, stop_at=None) -> list[tuple[int, float]]:
    """Publish `count` commands (stamp = publish wall time) and joint states; returns (stamp ns, force)."""
    from geometry_msgs.msg import WrenchStamped
    from rclpy.duration import Duration
    from sensor_msgs.msg import JointState

    from riser_msgs_py import contract as c
    from riser_msgs_py import monitoring as mon
    from riser_msgs_py import convert as cv

    pub = node.create_publisher(WrenchStamped, c.COMMAND, c.QOS_CONTROL)
    pub_state = node.create_publisher(JointState, c.PLANT_STATE, c.QOS_MONITOR)
    assert spin(30, lambda: pub.get_subscription_count() > 0 and pub_state.get_subscription_count() > 0)
    sent = []
    for k in range(count):
        ns = time.time_ns()
        value = 1e6 * math.sin(0.01 * k) + k * 1e-9
        pub.publish(cv.wrench_msg(value, ns))
        if k % 50 == 0:
            pub_state.publish(cv.joint_state(mon.PLANT_STATE_FIELDS, (value, 0.5, -1e-7, k, 2.0, k), ns))
        sent.append((ns, value))
        if stop_at is not None and stop_at(k):
            return sent
        if k % 500 == 499:  # the writer keeps the last QOS_CONTROL.depth (1000): a stalled reader misses none
            assert pub.wait_for_all_acked(Duration(seconds=30)), f"the recorder did not take the first {k + 1} commands"
        time.sleep(period)
    # before the writer goes: a sample not yet acknowledged would be lost with it
    assert pub.wait_for_all_acked(Duration(seconds=30)) and pub_state.wait_for_all_acked(Duration(seconds=30)), \
        "the recorder did not take every message"
    return sent


def test_record_info_and_read_back_every_message(tmp_path):
    env = ros_env(162, tmp_path)
    bag_path = tmp_path / "bag"
    rec = start([str(VENV_BIN / "riser-bag"), "record", str(bag_path), "--topics", "/riser/command",
                 "/riser/plant/state"], env, tmp_path / "record.log")
    try:
        with ros_node(162, tmp_path) as (node, spin):
            wait_for_text(tmp_path / "record.log", "recording 2 topics", rec)
            sent = publish_commands(node, spin, 2000, 0.0005)
            spin(1.0)
    finally:
        assert stop(rec) == 0, (tmp_path / "record.log").read_text()
    info = riser_bag("info", str(bag_path))
    assert info.returncode == 0 and "complete" in info.stdout
    rows = {line.split()[0]: line.split()[1:3] for line in info.stdout.splitlines() if line.startswith("  /")}
    assert rows["/riser/command"] == ["geometry_msgs/msg/WrenchStamped", str(len(sent))]
    assert rows["/riser/plant/state"] == ["sensor_msgs/msg/JointState", str(len(range(0, len(sent), 50)))]
    bag = rosbag2.open_bag(bag_path)
    assert commands(bag) == sent
    states = [(rosbag2.stamp_ns(m), list(m.name), list(m.position)) for _, m in bag.decoded("/riser/plant/state")]
    assert [s[0] for s in states] == [ns for k, (ns, _) in enumerate(sent) if k % 50 == 0]
    assert states[1][1] == ["p_tip", "slope", "shear3", "tau", "d", "sample"] and states[1][2][1:] == [0.5, -1e-7, 50, 2.0, 50]
    from riser_msgs_py.contract import QOS_CONTROL

    offered = bag.topics["/riser/command"].qos[0]  # the publisher's QoS, as ros2 bag records it
    assert offered["depth"] == QOS_CONTROL.depth and offered["reliability"] == "reliable"
    assert offered["durability"] == "transient_local"


def commands_on_disk(mcap_file: Path) -> int:
    """/riser/command messages in the complete chunks of an MCAP file that may still be being written; read with
    the mcap stream reader directly (not riser_plant.rosbag2), stopping at the first record that is not complete yet."""
    import struct

    from mcap.exceptions import McapError
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    if not mcap_file.exists():
        return 0
    topics, count = {}, 0
    with open(mcap_file, "rb") as fh:
        try:
            for record in StreamReader(fh, validate_crcs=True).records:
                if isinstance(record, Channel):
                    topics[record.id] = record.topic
                elif isinstance(record, Message) and topics.get(record.channel_id) == "/riser/command":
                    count += 1
        except (McapError, ValueError, struct.error):  # the chunk being written: everything before it was whole
            return count
    return count


def test_sigkilled_recorder_loses_only_what_came_after_its_last_flush(tmp_path):
    """Counts, not the test's clock. The recorder closes a chunk on its own flush timer (0.5 s); the test sees a
    flush as the messages on disk growing. After 1000 and after 2000 messages it waits until all of them are on
    disk; then it sends 1500 more, 1 ms apart (three flush periods), looking at the disk every 50, and SIGKILLs
    the recorder after the last without waiting."""
    from riser_plant.bringup.recording import start_recorder

    env = ros_env(163, tmp_path)
    bag_path = tmp_path / "bag"
    rec = start_recorder(bag_path, tmp_path, env, topics=["/riser/command", "/riser/plant/state"])
    mcap_file = bag_path / "bag_0.mcap"
    on_disk = {"latest": 0}

    try:
        with ros_node(163, tmp_path) as (node, spin):
            def checkpoint(k: int) -> bool:
                sent_so_far = k + 1
                if sent_so_far in (1000, 2000):  # the recorder's next flush puts all of them on disk
                    assert spin(30, lambda: commands_on_disk(mcap_file) >= sent_so_far), \
                        f"the first {sent_so_far} messages are not flushed: {commands_on_disk(mcap_file)} on disk"
                elif sent_so_far > 2000 and sent_so_far % 50 == 0:
                    on_disk["latest"] = commands_on_disk(mcap_file)
                if sent_so_far == 3500:
                    rec.proc.kill()  # SIGKILL, only the recorder this test started
                    return True
                return False

            sent = publish_commands(node, spin, 100000, 0.001, stop_at=checkpoint)
    finally:
        rec.stop()
    assert len(sent) == 3500
    # the recorder kept flushing by itself while the last 1500 messages came (three of its flush periods)
    assert on_disk["latest"] > 2000, on_disk["latest"]
    broken = rosbag2.open_bag(bag_path)
    assert not broken.complete and broken.problem
    got = commands(broken)
    assert got == sent[:len(got)]  # a prefix of what was sent, nothing garbled
    # and nothing that was on disk when the test last looked (at most 50 messages before the kill) is lost:
    # what is lost is at most what came after the recorder's last flush
    assert len(got) >= on_disk["latest"], (len(got), on_disk["latest"])
    info = riser_bag("info", str(bag_path))
    assert info.returncode == 0 and "INCOMPLETE" in info.stdout
    fixed = riser_bag("recover", str(bag_path))
    assert fixed.returncode == 0, fixed.stderr
    bag = rosbag2.open_bag(bag_path)
    assert bag.complete and commands(bag) == got
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([bag_path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert reader.message_count == bag.count


def one_line_error(proc: subprocess.CompletedProcess, *words: str) -> None:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert proc.stderr.startswith("riser-bag") and ": error: " in proc.stderr, proc.stderr
    assert all(w in proc.stderr for w in words), proc.stderr


def test_bad_bags_and_options_give_one_line_errors(tmp_path):
    one_line_error(riser_bag("info", str(tmp_path / "nothing")), "no such bag")
    (tmp_path / "notabag").mkdir()
    (tmp_path / "notabag" / "x.txt").write_text("hello")
    one_line_error(riser_bag("info", str(tmp_path / "notabag")), "no .mcap file")
    garbage = tmp_path / "garbage"
    garbage.mkdir()
    (garbage / "garbage_0.mcap").write_bytes(b"definitely not an mcap file" * 100)
    one_line_error(riser_bag("export", str(garbage), "--out", str(tmp_path / "x")), "not an MCAP file")
    header_only = tmp_path / "cut"
    header_only.mkdir()
    (header_only / "cut_0.mcap").write_bytes(REFERENCE.joinpath("paper_lockstep_3s_0.mcap").read_bytes()[:60])
    one_line_error(riser_bag("play", str(header_only)), "no complete chunk")
    one_line_error(riser_bag("play", str(REFERENCE), "--topics", "/riser/nope"), "unknown topic '/riser/nope'",
                   "allowed: /riser/sensors/displacement")
    one_line_error(riser_bag("record", str(tmp_path / "r"), "--exclude", "tf frames"), "invalid topic name 'tf frames'")
    one_line_error(riser_bag("record", str(tmp_path / "r"), "--all", "--topics", "/tf"), "not both")
    one_line_error(riser_bag("play", str(REFERENCE), "--start-offset", "1e3"), "outside the bag")
    one_line_error(riser_bag("record", str(REFERENCE)), "exists already")
    one_line_error(riser_bag("info"), "required: bag")


def test_truncated_bag_is_readable_and_recoverable(tmp_path):
    data = REFERENCE.joinpath("paper_lockstep_3s_0.mcap").read_bytes()
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "cut_0.mcap").write_bytes(data[: len(data) * 2 // 3])
    full = rosbag2.open_bag(REFERENCE)
    partial = rosbag2.open_bag(cut)
    assert not partial.complete and 0 < partial.count < full.count
    assert list(partial.messages()) == list(full.messages())[: partial.count]
    out = riser_bag("export", str(cut), "--out", str(tmp_path / "csv"), "--no-figures")
    assert out.returncode == 0 and "warning" in out.stderr
    assert riser_bag("recover", str(cut)).returncode == 0
    assert rosbag2.open_bag(cut).complete and (cut / "cut_0.mcap.truncated").is_file()
    assert "nothing to recover" in riser_bag("recover", str(cut)).stdout


def test_export_writes_csvs_and_the_figures(hil_run, tmp_path):
    out, bag = hil_run
    proc = riser_bag("export", str(bag.folder), "--out", str(tmp_path / "exp"))
    assert proc.returncode == 0, proc.stderr
    for name in ("riser_offset_3d.png", "vessel_offset.png", "control_inputs.png", "riser_command.csv"):
        assert (tmp_path / "exp" / name).stat().st_size > 0
    state = np.genfromtxt(tmp_path / "exp" / "riser_plant_state.csv", delimiter=",", names=True)
    trace = read_trace(out / "trace.csv")
    assert np.array_equal(state["stamp"], trace["t"]) and np.array_equal(state["positionp_tip"], trace["p_tip"])
    cmd = np.genfromtxt(tmp_path / "exp" / "riser_command.csv", delimiter=",", names=True)
    assert len(cmd) == bag.topics["/riser/command"].count
    assert list(cmd.dtype.names[:3]) == ["stamp", "log_time", "wrenchforcex"]
    import csv  # /diagnostics: one row per node status, the KeyValues as columns

    with open(tmp_path / "exp" / "diagnostics.csv") as fh:
        diag = list(csv.DictReader(fh))
    assert {r["name"] for r in diag} == {"plant", "controller", "backlash_actuator", "recorder"}
    assert {r["level"] for r in diag} <= {"0", "1", "2"} and all(r["name"] != "plant" or r["mode"] == "lockstep"
                                                                 for r in diag)
    # the recorded run comes out as riser-hil's own outputs: one assembler, the same numbers to the last bit
    exported = read_trace(tmp_path / "exp" / "trace.csv")
    assert list(exported) == list(trace) and all(np.array_equal(exported[c], trace[c]) for c in trace)
    assert np.array_equal(np.load(tmp_path / "exp" / "field.npz")["p"], np.load(out / "field.npz")["p"])
    summary = json.loads((tmp_path / "exp" / "summary.json").read_text())
    assert summary["metrics"] == json.loads((out / "summary.json").read_text())["metrics"]
    assert summary["params"]["control.controller"] == "adaptive_inverse_sd"  # the bag's own parameter file


def test_reference_bag(tmp_path):
    bag = rosbag2.open_bag(REFERENCE)
    assert bag.complete and REFERENCE.joinpath("paper_lockstep_3s_0.mcap").stat().st_size < 5e6
    assert {t.name: t.msgtype for t in bag.topics.values()} == {
        **{s: "geometry_msgs/msg/Vector3Stamped" for s in SENSORS[1:]},
        SENSORS[0]: "geometry_msgs/msg/PointStamped", "/riser/command": "geometry_msgs/msg/WrenchStamped",
        "/riser/thrust": "geometry_msgs/msg/WrenchStamped", "/riser/profile": "nav_msgs/msg/Path",
        "/riser/plant/state": "sensor_msgs/msg/JointState", "/riser/controller/state": "sensor_msgs/msg/JointState",
        "/riser/plant/metrics": "sensor_msgs/msg/JointState", "/clock": "rosgraph_msgs/msg/Clock"}
    thrust = {rosbag2.stamp_ns(m) for _, m in bag.decoded("/riser/thrust")}
    assert thrust == {k * 1_000_000 for k in range(3000)}
    assert len({rosbag2.stamp_ns(m) for _, m in bag.decoded("/riser/plant/state")}) == 61
    first = next(m for _, m in bag.decoded("/riser/plant/state"))
    assert rosbag2.stamp_ns(first) == 0 and dict(zip(first.name, first.position))["p_tip"] == pytest.approx(12 * math.sin(1), abs=1e-12)
    assert "controller: adaptive_inverse_sd" in bag.params_file.read_text()
    layout = (REPO / "bags" / "foxglove_layout.json").read_text()
    from riser_msgs_py.monitoring import CONTROLLER_STATE_FIELDS, PLANT_STATE_FIELDS

    # the layout's plots index the JointState arrays: p_tip and tau of the plant's state, gamma of the controller's
    plant, ctrl = PLANT_STATE_FIELDS.index, CONTROLLER_STATE_FIELDS.index
    for path in (f"/riser/plant/state.position[{plant('p_tip')}]", f"/riser/controller/state.position[{ctrl('gamma')}]",
                 f"/riser/plant/state.position[{plant('tau')}]", "/riser/profile"):
        assert path in layout
