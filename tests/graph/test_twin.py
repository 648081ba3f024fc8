"""riser-twin / riser-hil --composed: plant, actuator and controller in one process, as real processes.

Domains 180-199 (other test files use lower ranges). No wall-time asserts: counts, stamps and values."""
from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hil_checks import LOCKSTEP_EQUALITY_ARGS, assert_reproduces_headless, skip_unless_the_machine_keeps_time
from host_cpu import cpu_times
from riser_plant import rosbag2
from riser_core.runs.outputs import read_trace

HIL = [sys.executable, "-m", "riser_plant.bringup.hil"]
_domains = itertools.count(180 + (os.getpid() % 4) * 5)
CONTROL = ("/riser/sensors/displacement", "/riser/sensors/slope", "/riser/sensors/shear", "/riser/command",
           "/riser/thrust")


def twin_env(tmp: Path) -> dict:
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(180 + next(_domains) % 20), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR=str(tmp / "roslog"))
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


def riser_hil(tmp: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    res = subprocess.run(HIL + list(args), env=twin_env(tmp), capture_output=True, text=True, timeout=timeout, cwd=tmp)
    assert res.returncode == 0, res.stderr + res.stdout
    return res


def test_composed_lockstep_run_reproduces_the_headless_run_to_the_last_bit(tmp_path):
    res = riser_hil(tmp_path, *LOCKSTEP_EQUALITY_ARGS, "--composed", "--out", str(tmp_path / "hil"))
    assert_reproduces_headless(tmp_path / "hil")
    # one process ran the three nodes (and riser-hil reports its start-up)
    assert set(json.loads((tmp_path / "hil" / "logs" / "pids.json").read_text())) == {"twin"}
    log = (tmp_path / "hil" / "logs" / "twin.log").read_text()
    assert "twin: nodes ready: plant, backlash_actuator, controller in one process" in log
    summary = json.loads((tmp_path / "hil" / "summary.json").read_text())
    assert summary["hil"]["composed"] is True and summary["hil"]["startup_s"] > 0
    assert "start-up " in res.stdout


@pytest.mark.timing
def test_composed_realtime_run_closes_every_sample_and_writes_every_output_period(tmp_path):
    # at half real time (1 kHz samples 2 ms of wall time apart): what the composed graph closes and writes is the
    # point, on a machine where another process may hold a core (one busy core: 1531 of 2000 late at rtf 1); a
    # plant that closes its samples before their thrust arrives is ~all late at any rtf
    before = cpu_times()
    riser_hil(tmp_path, "--composed", "--mode", "realtime", "--rtf", "0.5", "--controller", "he2011",
              "--control-period", "0.001", "--duration", "2", "--no-figures", "--out", str(tmp_path / "rt"))
    summary = json.loads((tmp_path / "rt" / "summary.json").read_text())
    assert summary["hil"]["plant"]["samples"] == 2000
    trace = read_trace(tmp_path / "rt" / "trace.csv")  # every output period, stamped in simulation time
    assert np.array_equal(trace["t"], np.arange(41) * 50_000_000 / 1e9)
    assert "run complete: t = 2 s, 2000 samples" in (tmp_path / "rt" / "logs" / "twin.log").read_text()
    # the late count is a verdict on time: given only where the host left this VM its cores (seen: 1306 of 2000
    # late with one core busy and the host taking 24 % of the CPU time); samples 2 ms of wall time apart
    skip_unless_the_machine_keeps_time(summary, 0.002, "late samples of the composed realtime run", before)
    late = summary["hil"]["plant"]["late_samples"]
    assert late < 1000  # counted, never waited for; a plant that closes samples before their thrust gets ~all


def _plain(value):
    """A decoded (rosbags) message as nested tuples and lists, comparable with ==."""
    if hasattr(value, "__dataclass_fields__"):
        return tuple((name, _plain(getattr(value, name))) for name in value.__dataclass_fields__)
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def _content(bag, topic: str) -> list:
    """A topic's messages in order, every field decoded (not raw bytes: rclpy leaves the alignment padding
    after a string uninitialised); the metrics without their wall-clock timing fields."""
    from riser_core.tables.layouts import TIMING

    wall = {"wall", "latency_p50", "latency_p99", "latency_max", "latency_mean"} & set(TIMING.names)
    if topic == "/riser/command":  # the signature in frame_id carries a wall-clock freshness value: the signer only
        return [(rosbag2.stamp_ns(m), m.header.frame_id.split(".")[0], _plain(m.wrench)) for _, m in bag.decoded(topic)]
    if topic != "/riser/plant/metrics":
        return [_plain(m) for _, m in bag.decoded(topic)]
    return [(m.header.stamp.sec, m.header.stamp.nanosec,
             [(n, v) for n, v in zip(m.name, m.position) if n not in wall]) for _, m in bag.decoded(topic)]


def test_a_recorder_in_another_process_records_a_composed_run_like_a_three_process_one(tmp_path):
    """riser-hil --record runs the recorder as its own process: the composed run's bag has every sample of
    every control topic, and the same topics, counts, stamps and values as the bag of a three-process run."""

    bags = {}
    for label, extra in (("composed", ("--composed",)), ("three", ())):
        out = tmp_path / label
        riser_hil(tmp_path, "--mode", "lockstep", "--controller", "adaptive_inverse_sd", "--control-period", "0.001",
                  "--duration", "1", "--no-figures", "--out", str(out), "--record", str(out / "bag"), *extra)
        bags[label] = rosbag2.open_bag(out / "bag")
    composed, three = bags["composed"], bags["three"]
    assert composed.complete, composed.problem
    for topic in CONTROL:  # every sample, from 0 on
        stamps = [rosbag2.stamp_ns(m) for _, m in composed.decoded(topic)]
        assert sorted(set(stamps)) == [k * 1_000_000 for k in range(1000)], topic
    assert set(composed.topics) == set(three.topics)
    resent = any("re-sending" in (tmp_path / lbl / "logs" / f).read_text()
                 for lbl, f in (("composed", "twin.log"), ("three", "plant.log")))
    names = {label: {s.name for _, m in bag.decoded("/diagnostics") for s in m.status} for label, bag in bags.items()}
    assert names["composed"] == names["three"] == {"plant", "backlash_actuator", "controller", "recorder"}
    for topic in composed.topics:
        if topic == "/diagnostics":  # wall-time reports (1 Hz, counters at that instant): compared by node above
            continue
        if topic == "/parameter_events":  # one per declared key of a node declaring after the recorder matched
            continue  # it (start-up order, wall time): recorded in both bags (the topic sets above), not compared
        a, b = _content(composed, topic), _content(three, topic)
        if resent and topic != "/riser/plant/metrics":  # a re-sent sample is answered again: compare distinct ones
            a, b = [m for i, m in enumerate(a) if m not in a[:i]], [m for i, m in enumerate(b) if m not in b[:i]]
        assert len(a) == len(b), (topic, len(a), len(b))
        assert a == b, topic
        ta, tb = composed.topics[topic], three.topics[topic]
        # the offered profiles as a set: the recorder lists the publishers it had seen when it subscribed, and the
        # second publisher of /riser/faults (plant and actuator both write it) may come after that
        profiles = lambda t: sorted({json.dumps(q, sort_keys=True) for q in t.qos})  # noqa: E731
        assert (ta.msgtype, profiles(ta), ta.type_hash) == (tb.msgtype, profiles(tb), tb.type_hash), topic


@pytest.mark.parametrize("module", ["riser_plant.bringup.twin"])
def test_riser_twin_refuses_a_bad_parameter_with_one_line(tmp_path, module):
    res = subprocess.run([sys.executable, "-m", module, "--ros-args", "-p", "grid.dt:=0.5"], env=twin_env(tmp_path),
                         capture_output=True, text=True, timeout=120)
    out = res.stdout + res.stderr
    assert res.returncode == 2, out
    assert "is unstable for N = 20 segments" in out and "Traceback" not in out


def test_local_bus_encoders_and_copies_are_exact():
    """The struct encoders are in use for the four control-loop types and write what rclpy deserialises back
    to the same message; fast_copy gives an equal, independent message."""
    from geometry_msgs.msg import PointStamped, Vector3Stamped, WrenchStamped
    from rclpy.serialization import deserialize_message, serialize_message
    from rosgraph_msgs.msg import Clock

    from riser_msgs_py import convert as cv
    from riser_plant.bringup.twin import encoder_for, fast_copy

    rng = np.random.default_rng(12)
    built = {PointStamped: lambda v, ns: cv.displacement_msg(v, ns), Vector3Stamped: lambda v, ns: cv.shear_msg(v, 7.0, ns),
             WrenchStamped: lambda v, ns: cv.wrench_msg(v, ns), Clock: lambda v, ns: cv.clock_msg(ns)}
    for msg_type, build in built.items():
        enc = encoder_for(msg_type)
        assert enc is not None, msg_type
        for _ in range(200):
            msg = build(float(rng.normal() * 10.0 ** rng.integers(-9, 10)), int(rng.integers(0, 2**60)))
            data = enc(msg)
            assert deserialize_message(data, msg_type) == msg and len(data) == len(serialize_message(msg))
            copy = fast_copy(msg)
            assert copy == msg and copy is not msg
    msg = cv.wrench_msg(1.0, 5)
    copy = fast_copy(msg)
    cv.set_wrench(msg, 2.0, 6)  # the producer reuses its message: the queued copy keeps what was published
    assert cv.read_wrench(copy) == (5, 1.0)


def test_a_command_from_another_process_reaches_the_composed_actuator(tmp_path):
    """The LocalBus drops only the wire copies of what it delivered in-process: a command published by another
    process (this test) is answered by the composed actuator, through the backlash (5e6 N from rest -> 2e6 N)."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from riser_core.params import merge, to_ros_yaml
    from riser_msgs_py import contract as c
    from riser_msgs_py import convert as cv
    from helpers import params_with
    from rosutil import start, stop, wait_for

    env = twin_env(tmp_path)
    pfile = tmp_path / "params.yaml"  # no monitor will come: the plant never starts, the loop stays quiet
    pfile.write_text(to_ros_yaml(merge(params_with(), {"hil.expected_monitors": 5, "hil.watchdog_timeout": 60.0,
                                                        "hil.command_source": ""},
                                       "test")))
    proc = start([sys.executable, "-m", "riser_plant.bringup.twin", "--ros-args", "--params-file", str(pfile)], env,
                 tmp_path / "twin.log")
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = Node("probe", context=ctx)
    thrust: list = []
    node.create_subscription(WrenchStamped, c.THRUST, lambda m: thrust.append(cv.read_wrench(m)), c.QOS_CONTROL)
    pub = node.create_publisher(WrenchStamped, c.COMMAND, c.QOS_CONTROL)
    ex = SingleThreadedExecutor(context=ctx)  # this probe's own context (make_executor uses the default one)
    ex.add_node(node)
    spin = lambda: ex.spin_once(timeout_sec=0.05)  # noqa: E731
    try:
        assert wait_for(lambda: "twin: nodes ready" in (tmp_path / "twin.log").read_text(), 120)
        # the composed actuator's subscription and this probe's thrust subscription are matched
        assert wait_for(lambda: pub.get_subscription_count() > 0 and node.count_publishers(c.THRUST) > 0, 60, spin)
        pub.publish(cv.wrench_msg(5.0e6, 5_000_000))
        assert wait_for(lambda: (5_000_000, 2.0e6) in thrust, 30, spin), (thrust, (tmp_path / "twin.log").read_text())
    finally:
        stop(proc)
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    assert thrust.count((5_000_000, 2.0e6)) == 1
