"""Faults in the ROS graph, real processes: a faults file gives the lockstep run of riser-sim bit for bit and is
reported on /riser/faults, in the bag, the logs and summary.json; the plant rejects a NaN or
inf thrust and holds the previous one; a diverging run stops with a clear error, a final metrics message and a
complete bag. ROS domains 150-159."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

from bag_helpers import ros_env
from hil_checks import COMMON_ARGS, EQUALITY_CASES, assert_reproduces_headless
from riser_core.params import load_params, merge, to_ros_yaml
from riser_core.runs.simulation import Scenario, run
from riser_plant import rosbag2
from rosutil import node_cmd, start, stop, wait_for

HIL = [sys.executable, "-m", "riser_plant.bringup.hil"]
FAULTS = """\
seed: 11
faults:
  - {target: displacement, type: bias, start: 0.5, end: 1.5, value: 0.25}
  - {target: slope, type: noise, start: 0.2, std: 2.0e-4}
  - {target: shear, type: delay, start: 0.3, end: 2.0, samples: 4}
  - {target: displacement, type: scale, start: 1.0, end: 2.5, factor: 0.9}
  - {target: thruster, type: loss, start: 1.0, fraction: 0.4}
  - {target: thruster, type: stuck, start: 2.0, end: 2.4}
"""


def test_a_faults_file_gives_the_headless_run_in_lockstep_bit_for_bit_and_is_reported(tmp_path):
    faults = tmp_path / "faults.yaml"
    faults.write_text(FAULTS)
    out, bag_dir = tmp_path / "hil", tmp_path / "bag"
    res = subprocess.run(HIL + [*COMMON_ARGS, *EQUALITY_CASES["thruster.yaml-10ms"][0], "--faults", str(faults),
                                "--out", str(out), "--record", str(bag_dir)],
                         env=ros_env(150, tmp_path), capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert res.returncode == 0, res.stderr + res.stdout
    assert_reproduces_headless(out, "thruster.yaml-10ms", extra_sets=(f"faults.file={faults}",))
    # the faults did change the run: without them the same scenario gives another trace
    params = load_params(["thruster.yaml"], ["control.period=0.01", "riser.d_a=2e5"])
    clean = run(Scenario(params, 3.0))
    faulted = run(Scenario(merge(params, {"faults.file": str(faults)}, "test"), 3.0))
    assert not np.array_equal(clean.column("tau"), faulted.column("tau"))
    # summary.json lists every fault with the samples the nodes applied it to: the headless counts
    summary = json.loads((out / "summary.json").read_text())
    assert [f["samples_applied"] for f in summary["faults"]] == [f["samples_applied"] for f in faulted.faults]
    assert [f["samples_applied"] for f in faulted.faults] == [100, 280, 170, 150, 200, 40]  # [start, end) / 10 ms
    assert (out / "faults.yaml").read_text() == FAULTS  # the run's own copy, which the nodes loaded
    assert "fault injected: displacement scale 0.9 from 1 s to 2.5 s: 150 samples" in res.stdout
    # onsets and ends in the node logs
    plant_log, act_log = (out / "logs" / "plant.log").read_text(), (out / "logs" / "backlash_actuator.log").read_text()
    assert "fault f1 active from t = 0.5 s" in plant_log and "fault f1 ended at t = 1.5 s (100 samples)" in plant_log
    assert "fault f6 active from t = 2 s" in act_log and "fault f6 ended at t = 2.4 s (40 samples)" in act_log
    # /riser/faults in the bag: each node's faults, active flags at each change, the counts at the last sample
    bag = rosbag2.open_bag(bag_dir)
    assert bag.complete, bag.problem
    reports = [(rosbag2.stamp_ns(m), list(m.name), list(m.position), list(m.velocity))
               for _, m in bag.decoded("/riser/faults")]
    sensor = [r for r in reports if r[1] and r[1][0].startswith("f1:")]
    thruster = [r for r in reports if r[1] and r[1][0].startswith("f5:")]
    assert sensor[0][2] == [0.0, 0.0, 0.0, 0.0] and thruster[0][2] == [0.0, 0.0]  # at start: none active
    at = {ns: pos for ns, _, pos, _ in sensor}
    assert at[500_000_000] == [1.0, 1.0, 1.0, 0.0] and at[1_500_000_000] == [0.0, 1.0, 1.0, 1.0]
    assert {ns: pos for ns, _, pos, _ in thruster}[2_000_000_000] == [1.0, 1.0]
    assert max(r[3] for r in sensor)[:4] == [100.0, 280.0, 170.0, 150.0]
    assert max(r[3] for r in thruster) == [200.0, 40.0]
    # riser-bag export lists them too, from the recorded reports
    from riser_plant.bagtools.cli import main as riser_bag

    assert riser_bag(["export", str(bag_dir), "--out", str(tmp_path / "exp"), "--no-figures"]) == 0
    exported = json.loads((tmp_path / "exp" / "summary.json").read_text())["faults"]
    assert [(f["label"].split(":")[0], f["samples_applied"]) for f in exported] == [
        ("f1", 100), ("f2", 280), ("f3", 170), ("f4", 150), ("f5", 200), ("f6", 40)]
    assert exported[0]["label"] == "f1: displacement bias 0.25 m from 0.5 s to 1.5 s"


def plant_params(tmp_path: Path, **extra) -> Path:
    params = merge(load_params(sets=["control.controller=he2011", "control.period=0.001", "output.period=0.001"]),
                   {"hil.duration": 0.05, "hil.expected_monitors": 2, **extra}, "test")
    path = tmp_path / "params.yaml"
    path.write_text(to_ros_yaml(params))
    return path


def test_the_plant_rejects_non_finite_thrust_and_a_diverging_run_stops_with_final_metrics_and_a_complete_bag(
        tmp_path, monkeypatch):
    """A real plant process and a real recorder; this test is the actuator and the controller: thrust 1e5 k N for
    sample k, except NaN at k = 3 and +inf at k = 5 and 6 (never integrated: the thrust held stays in force,
    counted, logged), then 1e18 N from k = 10 on, which drives |p| past output.divergence_limit within a sample:
    the plant stops the integration with a clear error and a final metrics message (done = 2), and the bag being
    recorded is complete."""
    import rclpy
    from geometry_msgs.msg import PointStamped, Vector3Stamped, WrenchStamped
    from nav_msgs.msg import Path as PathMsg
    from rclpy.duration import Duration
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from riser_msgs_py import contract as c
    from riser_msgs_py import convert as cv
    from riser_plant.bringup.recording import start_recorder

    env = ros_env(151, tmp_path)
    for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOG_DIR"):
        monkeypatch.setenv(key, env[key])
    params = plant_params(tmp_path)
    plant = start(node_cmd("riser_plant.plant_node", params), env, tmp_path / "plant.log")
    rclpy.init(domain_id=151)
    recorder = None
    try:
        node = Node("fake_actuator")
        thrust = node.create_publisher(WrenchStamped, c.THRUST, c.QOS_CONTROL)
        node.create_publisher(WrenchStamped, c.COMMAND, c.QOS_CONTROL)
        node.create_publisher(JointState, c.CONTROLLER_STATE, c.QOS_MONITOR)
        got: dict = {"state": {}, "metrics": None}
        bad = {3: math.nan, 5: math.inf, 6: math.inf}

        def on_sensor(msg):
            ns = cv.stamp_ns(msg.header.stamp)
            k = ns // 1_000_000
            thrust.publish(cv.wrench_msg(bad.get(k, 1e5 * k if k < 10 else 1e18), ns))

        def on_metrics(msg):
            got["metrics"] = cv.read_joint_state(msg)

        subs = [node.create_subscription(PointStamped, c.SENSOR_DISPLACEMENT, on_sensor, c.QOS_CONTROL)]
        subs += [node.create_subscription(Vector3Stamped, t, lambda m: None, c.QOS_CONTROL)
                 for t in (c.SENSOR_SLOPE, c.SENSOR_SHEAR)]
        subs += [node.create_subscription(WrenchStamped, c.COMMAND, lambda m: None, c.QOS_CONTROL),
                 node.create_subscription(JointState, c.CONTROLLER_STATE, lambda m: None, c.QOS_MONITOR),
                 node.create_subscription(PathMsg, c.PROFILE, lambda m: None, c.QOS_MONITOR),
                 node.create_subscription(JointState, c.PLANT_METRICS, on_metrics, c.QOS_LATCHED),
                 node.create_subscription(JointState, c.PLANT_STATE,
                                          lambda m: got["state"].__setitem__(cv.stamp_ns(m.header.stamp),
                                                                             cv.read_joint_state(m)), c.QOS_MONITOR)]
        recorder = start_recorder(tmp_path / "bag", tmp_path, env, params_file=params,
                                  topics=[c.PLANT_STATE, c.PLANT_METRICS, c.THRUST, c.PROFILE, c.CONTROLLER_STATE])
        done = wait_for(lambda: got["metrics"] is not None and got["metrics"]["done"] > 0, 90,
                        spin=lambda: rclpy.spin_once(node, timeout_sec=0.05))
        assert done, (tmp_path / "plant.log").read_text()
        wait_for(lambda: len(got["state"]) >= 11, 10, spin=lambda: rclpy.spin_once(node, timeout_sec=0.05))
        # the recorder has every thrust this probe sent before the writer goes (an unacknowledged one is lost with it)
        assert thrust.wait_for_all_acked(Duration(seconds=30)), "the recorder did not take every /riser/thrust"
        node.destroy_node()
    finally:
        rclpy.shutdown()
        if recorder is not None:
            recorder.stop()
        stop(plant)
    tau = {ns // 1_000_000: s["tau"] for ns, s in got["state"].items()}
    assert [tau[k] for k in range(11)] == [0.0, 1e5, 2e5, 2e5, 4e5, 4e5, 4e5, 7e5, 8e5, 9e5, 1e18]
    m = got["metrics"]
    assert m["rejected_thrust"] == 3.0 and m["done"] == 2.0 and m["t"] == 0.011  # stopped after sample 10
    log = (tmp_path / "plant.log").read_text()
    assert "rejected a non-finite thrust (nan) for t = 0.003 s: holding 200000 N (1 rejected so far)" in log
    assert "the closed loop diverged at t = 0.011 s" in log
    assert "is not below output.divergence_limit = 10000 m; integration stopped, final metrics published" in log
    bag = rosbag2.open_bag(tmp_path / "bag")
    assert bag.complete, bag.problem  # metadata.yaml written, footer, every chunk readable
    assert (tmp_path / "bag" / "metadata.yaml").is_file()
    final = [dict(zip(msg.name, msg.position)) for _, msg in bag.decoded(c.PLANT_METRICS)][-1]
    assert final["done"] == 2.0 and final["rejected_thrust"] == 3.0
    assert {rosbag2.stamp_ns(msg) for _, msg in bag.decoded(c.THRUST)} >= {k * 1_000_000 for k in range(11)}
