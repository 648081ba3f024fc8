"""riser-bag record records what a user asks for: any topic of the graph (its type discovered, /rosout too),
--all (also topics that appear later), with the QoS its publishers offer; the bag decodes with Foxglove's
Python decoder (mcap-ros2-support) as well as with rosbags; a recorder told whose health reports to expect
drains until the bag has them. ROS domains 207-209."""
from __future__ import annotations

from pathlib import Path

from bag_helpers import VENV_BIN, distinct, ros_env, ros_node, start, stop, wait_for_text
from riser_plant import rosbag2


def publish_and_record(tmp_path: Path, domain: int, record_args: list[str]):
    """A test node publishes a driver-like topic (best effort, depth 7), a latched one and logs to /rosout while
    `riser-bag record` runs; returns (bag, values sent on /acme/rpm, log texts)."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64, String

    env = ros_env(domain, tmp_path)
    bag_path = tmp_path / "bag"
    sent, logs = [], []
    with ros_node(domain, tmp_path, name="acme_driver") as (node, spin):
        rpm = node.create_publisher(Float64, "/acme/rpm", QoSProfile(depth=7, reliability=ReliabilityPolicy.BEST_EFFORT))
        mode = node.create_publisher(String, "/acme/mode", QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        mode.publish(String(data="dp"))  # latched before the recorder starts: transient local brings it
        rec = start([str(VENV_BIN / "riser-bag"), "record", str(bag_path), *record_args], env, tmp_path / "record.log")
        try:
            wait_for_text(tmp_path / "record.log", "recorder: ready", rec, timeout=60)
            assert spin(30, lambda: rpm.get_subscription_count() > 0), "the recorder never subscribed to /acme/rpm"
            for k in range(200):
                rpm.publish(Float64(data=0.5 * k))
                sent.append(0.5 * k)
                if k % 50 == 0:
                    text = f"driver status {k}"
                    node.get_logger().info(text)
                    logs.append(text)
                spin(0.005)
            spin(1.0)
        finally:
            assert stop(rec) == 0, (tmp_path / "record.log").read_text()
    return rosbag2.open_bag(bag_path), sent, logs


def test_record_named_topics_of_any_type_with_the_offered_qos(tmp_path):
    bag, sent, logs = publish_and_record(tmp_path, 207, ["--topics", "/acme/rpm", "/acme/mode", "/rosout"])
    assert set(bag.topics) == {"/acme/rpm", "/acme/mode", "/rosout"}
    assert bag.topics["/acme/rpm"].msgtype == "std_msgs/msg/Float64"
    assert bag.topics["/rosout"].msgtype == "rcl_interfaces/msg/Log"
    got = [m.data for _, m in bag.decoded("/acme/rpm")]
    # best effort on loopback: nearly all, in order (a dropped one leaves a gap, never a reordering)
    assert set(got) <= set(sent) and got == sorted(got) and len(got) >= 0.9 * len(sent), (len(got), len(sent))
    assert [m.data for _, m in bag.decoded("/acme/mode")] == ["dp"]
    rosout = [m.msg for _, m in bag.decoded("/rosout") if m.name == "acme_driver"]
    assert set(logs) <= set(rosout), (logs, rosout)
    # what the one publisher offers, as discovery reports it (it does not carry the history: "unknown", depth 0,
    # as ros2 bag records it), not a contract's profile
    (offered,) = bag.topics["/acme/rpm"].qos
    assert (offered["reliability"], offered["durability"], offered["history"]) == ("best_effort", "volatile", "unknown")
    (latched,) = bag.topics["/acme/mode"].qos
    assert (latched["reliability"], latched["durability"]) == ("reliable", "transient_local")
    assert bag.topics["/rosout"].qos[0]["lifespan"] == {"sec": 10, "nsec": 0}  # rclpy's /rosout publisher: 10 s


def test_record_all_and_decode_with_mcap_ros2_support(tmp_path):
    bag, sent, _ = publish_and_record(tmp_path, 208, ["--all", "--exclude", "/parameter_events"])
    assert {"/acme/rpm", "/acme/mode", "/rosout"} <= set(bag.topics) and "/parameter_events" not in bag.topics
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    decoded: dict[str, list] = {}
    with open(bag.file, "rb") as fh:
        for _, channel, _, msg in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            decoded.setdefault(channel.topic, []).append(msg)
    assert [m.data for m in decoded["/acme/rpm"]] == [m.data for _, m in bag.decoded("/acme/rpm")]
    rpm = [m.data for m in decoded["/acme/rpm"]]
    assert rpm and set(rpm) <= set(sent) and rpm == sorted(rpm)  # best effort: in order, gaps allowed
    assert [m.data for m in decoded["/acme/mode"]] == ["dp"]
    assert {m.msg for m in decoded["/rosout"]} == {m.msg for _, m in bag.decoded("/rosout")}


def test_a_recorder_told_whose_reports_to_expect_drains_until_the_bag_has_them(tmp_path):
    """A node's /diagnostics report can come a second after the recorder matched it (1 Hz, wall time): riser-hil
    names its nodes in `expect_reports`, and the recorder, once stopped, drains until the bag holds a report of
    each. Here the report comes well after the drain's quiet spell (0.3 s) and within its bound (5 s)."""
    import signal
    import subprocess

    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from riser_msgs_py import diagnostics as dg
    from riser_plant.bringup.recording import recorder_command

    env = ros_env(209, tmp_path)
    bag_path = tmp_path / "bag"
    with ros_node(209, tmp_path, name="late_node") as (node, spin):
        pub = node.create_publisher(DiagnosticArray, dg.DIAGNOSTICS, dg.QOS_DIAGNOSTICS)
        cmd = recorder_command(bag_path, topics=[dg.DIAGNOSTICS], expect_reports=["late_node"])
        rec = start(cmd, env, tmp_path / "record.log")
        try:
            wait_for_text(tmp_path / "record.log", "recorder: ready", rec, timeout=60)
            assert spin(30, lambda: pub.get_subscription_count() > 0), "the recorder never subscribed to /diagnostics"
            rec.send_signal(signal.SIGINT)
            try:  # the recorder must still be draining, waiting for the report it was told to expect
                rec.wait(timeout=1.0)
                raise AssertionError("the recorder ended its drain without the report of late_node: "
                                     + (tmp_path / "record.log").read_text())
            except subprocess.TimeoutExpired:
                pass
            pub.publish(DiagnosticArray(status=[DiagnosticStatus(name="late_node", message="late")]))
            assert spin(30, lambda: rec.poll() is not None), "the recorder did not end once the report was in"
        finally:
            assert stop(rec) == 0, (tmp_path / "record.log").read_text()
    bag = rosbag2.open_bag(bag_path)
    assert "late_node" in {s.name for _, m in bag.decoded(dg.DIAGNOSTICS) for s in m.status}
    assert "ended by quiet" in (tmp_path / "record.log").read_text()


def test_a_recorder_stopped_while_900_clocks_go_out_still_records_every_one(tmp_path):
    """/clock's publisher keeps the last 1000 samples for a reliable reader that falls behind, as the control
    topics' publishers do (contract.QOS_CLOCK): a recorder that does not run while 900 /clock messages go out
    (SIGSTOP: a stall of a loaded machine, here made on purpose) still records every one. With a history of 10
    the shared-memory queue of the recorder's port (~500 messages) overflows and 336 of these 920 were lost.
    The plant's metrics, one per 20 /clock here (its output period at 1 kHz is 50 samples), go through the same
    port: their publisher's history (the contract's, 200) repairs them too; with a history of 1 a stalled
    recorder kept only the newest of those published while it was stopped. A sample the middleware hands the
    recorder twice is a byte-identical copy (a repeat, not a loss: checked to be no more than that)."""
    import os
    import signal

    from rclpy.duration import Duration
    from rosgraph_msgs.msg import Clock
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from rosutil import new_domain
    from riser_msgs_py import contract as c
    from riser_msgs_py import convert as cv
    from riser_plant.bringup.recording import recorder_command

    domain = new_domain()
    env = ros_env(domain, tmp_path)
    bag_path = tmp_path / "bag"
    with ros_node(domain, tmp_path, name="clock_source") as (node, spin):
        pub = node.create_publisher(Clock, c.CLOCK, c.QOS_CLOCK)
        mpub = node.create_publisher(JointState, c.PLANT_METRICS, c.TOPICS[c.PLANT_METRICS].qos)
        rec = start(recorder_command(bag_path, topics=[c.CLOCK, c.PLANT_METRICS]), env, tmp_path / "record.log")

        def publish(ns: int) -> None:
            pub.publish(cv.clock_msg(ns))
            if ns % 20_000_000 == 0:
                mpub.publish(cv.joint_state(("t",), (ns / 1e9,), ns))

        try:
            wait_for_text(tmp_path / "record.log", "recorder: ready", rec, timeout=60)
            assert spin(30, lambda: pub.get_subscription_count() > 0 and mpub.get_subscription_count() > 0), \
                "the recorder never subscribed to /clock and the metrics"
            stamps = [k * 1_000_000 for k in range(1, 921)]
            for ns in stamps[:10]:
                publish(ns)
            assert pub.wait_for_all_acked(Duration(seconds=30)), "the recorder did not take the first /clock messages"
            os.kill(rec.pid, signal.SIGSTOP)
            try:
                for ns in stamps[10:910]:
                    publish(ns)
            finally:
                os.kill(rec.pid, signal.SIGCONT)
            for ns in stamps[910:]:
                publish(ns)
            # generous bounds (the repair of a reliable reader runs on the writer's heartbeats: a loaded machine
            # takes seconds); whether they held is asserted after the bag is closed, with what the bag holds
            caught_up = {c.CLOCK: pub.wait_for_all_acked(Duration(seconds=60)),
                         c.PLANT_METRICS: mpub.wait_for_all_acked(Duration(seconds=30))}
        finally:
            code = stop(rec, grace=30)
    log = (tmp_path / "record.log").read_text()
    assert code == 0, log
    sent = {c.CLOCK: stamps, c.PLANT_METRICS: [ns for ns in stamps if ns % 20_000_000 == 0]}
    stamp_of = {c.CLOCK: lambda data: cv.stamp_ns(deserialize_message(data, Clock).clock),
                c.PLANT_METRICS: lambda data: rosbag2.stamp_ns(deserialize_message(data, JointState))}
    got: dict[str, list[tuple[int, bytes]]] = {}
    for topic, _, data in rosbag2.open_bag(bag_path).messages([c.CLOCK, c.PLANT_METRICS]):
        got.setdefault(topic, []).append((stamp_of[topic](data), data))
    for topic, want in sent.items():
        rows = got.get(topic, [])
        # a reliable reader may be handed a sample a second time (seen with Fast DDS after such a stall: the
        # metrics' samples once at the resume and again with the repair): only ever a byte-identical copy
        first = dict(distinct(rows, f"{topic}: two messages stamped (ns)"))
        missing = [ns for ns in want if ns not in first]
        assert not missing and list(first) == want, \
            (f"{topic}: {len(missing)} of {len(want)} missing from the bag (first missing: {missing[:5]}), "
             f"{len(rows)} messages in it; acknowledged by the recorder: {caught_up[topic]}\n{log}")
        assert caught_up[topic], f"{topic}: the bag is complete but the writer saw no acknowledgement of it\n{log}"
