"""Parameters of running nodes through a real rclpy parameter client: every node's descriptors (type, range,
read-only, allowed values) are riser_core's descriptor table, and the controller's gains change at run time,
from the next sample on, exactly as riser_core's Controller does when it is retuned before that sample; a
refused change leaves the values in force; the change is in the bag (/parameter_events)."""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import params_with
from rosutil import node_cmd, ros_env, start, stop, wait_for
from riser_core.control.controllers import Controller
from riser_core.params import merge, to_ros_yaml
from riser_core.tables.descriptors import BY_NAME

rclpy = pytest.importorskip("rclpy")  # pinned in the lock; the ROS tests of this repository need it

PERIOD_NS = 10_000_000
G = "adaptive_inverse_hil."


def signals(k: int) -> tuple[float, float, float]:
    t = k * PERIOD_NS / 1e9
    return 2.0 + 0.3 * math.sin(0.9 * t), 1e-3 * math.cos(0.4 * t) + 2e-3, -1e-7 * (1.0 + 0.5 * math.sin(0.3 * t))


def hil_params():
    return params_with("control.controller=adaptive_inverse_hil", "control.period=0.01", "thruster.tau_max=2e6",
                       "thruster.rate_max=1e6", "hil.mode=realtime", "guard.stale_timeout=30.0")


class Probe:
    """A test node in the run's domain: a parameter client per target node, the sensor publishers, the commands."""

    def __init__(self, env: dict) -> None:
        from geometry_msgs.msg import PointStamped, Vector3Stamped, WrenchStamped
        from rclpy.node import Node

        from riser_msgs_py import contract as c
        from riser_msgs_py import convert as cv
        from riser_msgs_py.node_utils import make_executor

        self.cv = cv
        rclpy.init(domain_id=int(env["ROS_DOMAIN_ID"]))
        self.node = Node("param_probe")
        self.cmds: list[tuple[int, float]] = []
        self.node.create_subscription(WrenchStamped, c.COMMAND, lambda m: self.cmds.append(cv.read_wrench(m)[:2]),
                                      c.QOS_CONTROL)
        self.pubs = [self.node.create_publisher(PointStamped, c.SENSOR_DISPLACEMENT, c.QOS_CONTROL),
                     self.node.create_publisher(Vector3Stamped, c.SENSOR_SLOPE, c.QOS_CONTROL),
                     self.node.create_publisher(Vector3Stamped, c.SENSOR_SHEAR, c.QOS_CONTROL)]
        self.ex = make_executor()
        self.ex.add_node(self.node)

    def spin(self) -> None:
        self.ex.spin_once(timeout_sec=0.02)

    def client(self, name: str):
        from rclpy.parameter_client import AsyncParameterClient

        client = AsyncParameterClient(self.node, name)
        assert wait_for(lambda: client.services_are_ready(), 60, self.spin), f"no parameter services of /{name}"
        return client

    def result(self, future, what: str):
        assert wait_for(future.done, 30, self.spin), f"no answer to {what}"
        return future.result()

    def send(self, k: int) -> float:
        """Publish sample k's sensors; the command the controller answers it with."""
        ns, y, cv, at = k * PERIOD_NS, signals(k), self.cv, len(self.cmds)
        for pub, msg in zip(self.pubs, (cv.displacement_msg(y[0], ns), cv.slope_msg(y[1], ns), cv.shear_msg(y[2], 1.5e7, ns))):
            pub.publish(msg)
        assert wait_for(lambda: any(m[0] == ns for m in self.cmds[at:]), 20, self.spin), f"no command for sample {k}"
        return next(m[1] for m in self.cmds[at:] if m[0] == ns)

    def close(self) -> None:
        self.ex.shutdown()
        self.node.destroy_node()
        rclpy.shutdown()


def test_describe_returns_the_descriptor_table_on_every_node(tmp_path):
    from rcl_interfaces.msg import ParameterType

    env = ros_env(tmp_path)
    pfile = tmp_path / "params.yaml"
    pfile.write_text(to_ros_yaml(hil_params()))
    procs = [start(node_cmd("riser_controller.controller_node", pfile), env, tmp_path / "ctrl.log"),
             start(node_cmd("riser_plant.drivers.backlash_actuator", pfile), env, tmp_path / "act.log")]
    probe = Probe(env)
    try:
        keys = [G + "kappa1", "grid.segments", "control.controller", "thruster.tau_max", "disturbance.omegas",
                G + "tau_frac"]
        got = {}
        for name in ("controller", "backlash_actuator"):
            client = probe.client(name)
            got[name] = {d.name: d for d in probe.result(client.describe_parameters(keys), f"describe on {name}").descriptors}
        ctrl, act = got["controller"], got["backlash_actuator"]
        k1 = ctrl[G + "kappa1"]
        assert k1.type == ParameterType.PARAMETER_DOUBLE and not k1.read_only
        assert "kappa1 of the command tau_d (15) [N s/m]" in k1.description and "next sample" in k1.description
        assert k1.additional_constraints == "allowed: a number > 0 [N s/m]"
        assert not k1.floating_point_range  # an open bound (> 0) is not a ROS range
        seg = ctrl["grid.segments"]
        assert seg.type == ParameterType.PARAMETER_INTEGER and seg.read_only
        assert (seg.integer_range[0].from_value, seg.integer_range[0].to_value) == (4, 100000)
        choice = ctrl["control.controller"]
        assert choice.read_only and choice.type == ParameterType.PARAMETER_STRING
        assert choice.additional_constraints.startswith("allowed: one of none, adaptive_inverse, ")
        tau = ctrl["thruster.tau_max"]
        assert tau.floating_point_range[0].from_value == 0.0 and tau.floating_point_range[0].to_value == math.inf
        assert not tau.read_only and act["thruster.tau_max"].read_only  # tunable on the controller only
        assert ctrl["disturbance.omegas"].type == ParameterType.PARAMETER_DOUBLE_ARRAY
        assert ctrl[G + "tau_frac"].additional_constraints == "allowed: a number in (0, 1]"
        for name, d in act.items():
            assert d.description.startswith(BY_NAME[name].description), name
    finally:
        stop(*procs)
        probe.close()


def test_a_gain_set_on_the_running_controller_is_in_force_from_the_next_sample(tmp_path):
    from rclpy.parameter import Parameter

    env = ros_env(tmp_path)
    params = hil_params()
    pfile = tmp_path / "params.yaml"
    pfile.write_text(to_ros_yaml(params))
    bag = tmp_path / "bag"
    procs = [start(node_cmd("riser_controller.controller_node", pfile), env, tmp_path / "ctrl.log"),
             start([str(Path(sys.executable).parent / "riser-bag"), "record", str(bag)], env, tmp_path / "rec.log")]
    # the oracle: riser_core's controller, retuned before sample 10; and one never retuned (the change must show)
    tuned, untouched = Controller("adaptive_inverse_hil", params, 0.01), Controller("adaptive_inverse_hil", params, 0.01)
    changes = {G + "kappa1": 8.0e6, "thruster.rate_max": 5.0e5}
    probe = Probe(env)
    try:
        assert wait_for(lambda: all(p.get_subscription_count() > 0 for p in probe.pubs), 60, probe.spin), \
            (tmp_path / "ctrl.log").read_text()
        assert wait_for(lambda: "recorder: ready" in (tmp_path / "rec.log").read_text(), 60, probe.spin), \
            (tmp_path / "rec.log").read_text()
        client = probe.client("controller")
        for k in range(10):
            assert probe.send(k) == tuned.update(*signals(k)) == untouched.update(*signals(k)), k
        # refused: a value its rule forbids, a cross-key check of the law, a read-only key; the reason says why
        for bad, reason in (({G + "kappa1": -1.0}, "adaptive_inverse_hil.kappa1 must be > 0, got -1.0; allowed: a number > 0"),
                            ({G + "lambda_max": 0.2}, "lambda_hat0 must lie in its projection set"),
                            ({"grid.dt": 1e-4}, "read-only")):
            res = probe.result(client.set_parameters([Parameter(k, value=v) for k, v in bad.items()]), f"set {bad}")
            assert not any(r.successful for r in res.results), bad
            assert any(reason in r.reason for r in res.results), [r.reason for r in res.results]
        res = probe.result(client.set_parameters([Parameter(k, value=v) for k, v in changes.items()]), "set kappa1")
        assert all(r.successful for r in res.results), [r.reason for r in res.results]
        values = probe.result(client.get_parameters([G + "kappa1", G + "tau_frac", G + "lambda_max", "grid.dt"]), "get")
        assert [v.double_value for v in values.values] == [8.0e6, params[G + "tau_frac"], params[G + "lambda_max"],
                                                           params["grid.dt"]]  # the refused ones unchanged
        tuned.apply(tuned.tuning(merge(params, changes, "test")))
        for k in range(10, 25):
            gamma = probe.send(k)
            assert gamma == tuned.update(*signals(k)), k
            assert gamma != untouched.update(*signals(k)), k  # the new gain acts on every sample from 10 on
    finally:
        stop(*procs)
        probe.close()
    log = (tmp_path / "ctrl.log").read_text()
    assert ("tuning in force from the sample at t = 0.100000 s: adaptive_inverse_hil.kappa1 4000000.0 -> 8000000.0, "
            "thruster.rate_max 1000000.0 -> 500000.0") in log
    assert "parameter change refused: adaptive_inverse_hil.kappa1 must be > 0" in log
    assert "Traceback" not in log
    # the bag: the accepted change on /parameter_events, as riser-bag records by default
    from rclpy.serialization import deserialize_message
    from rcl_interfaces.msg import ParameterEvent

    from riser_plant import rosbag2

    events = [deserialize_message(raw, ParameterEvent) for _, _, raw in rosbag2.open_bag(bag).messages(["/parameter_events"])]
    changed = [(e.node, p.name, p.value.double_value) for e in events for p in e.changed_parameters]
    assert ("/controller", G + "kappa1", 8.0e6) in changed and ("/controller", "thruster.rate_max", 5.0e5) in changed
    assert not any(name == "grid.dt" for _, name, _ in changed)


def test_a_node_refuses_a_parameter_file_value_outside_the_table_with_the_allowed_values(tmp_path):
    env = ros_env(tmp_path)
    pfile = tmp_path / "params.yaml"
    pfile.write_text("/**:\n  ros__parameters:\n    guard:\n      safe_command: brake\n")
    res = subprocess.run(node_cmd("riser_controller.controller_node", pfile), env=env, capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 2
    assert "guard.safe_command: 'brake' is not allowed; allowed: one of hold, ramp" in res.stdout + res.stderr


def test_a_gain_changed_during_a_lockstep_run_matches_the_headless_run_tuned_at_that_sample(tmp_path):
    """riser-hil lockstep (plant, actuator, controller as processes) with kappa1 changed mid-run (100 commands out
    and the controller's first /diagnostics report seen): the run's trace equals, bit for bit, riser_core's
    headless run with the same change put in force at the sample the controller logged; the untuned headless
    run differs; the bag has the /parameter_events message."""
    import re

    import numpy as np
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from rcl_interfaces.msg import ParameterEvent
    from rclpy.parameter import Parameter
    from rclpy.serialization import deserialize_message

    from riser_core.params import load_params
    from riser_core.runs.outputs import read_trace
    from riser_core.runs.simulation import Scenario, run
    from riser_msgs_py import contract as c
    from riser_plant import rosbag2

    env = ros_env(tmp_path)
    out, bag, duration = tmp_path / "hil", tmp_path / "bag", 15.0  # 1500 samples: ~1-5 s of wall time
    hil = start([sys.executable, "-m", "riser_plant.bringup.hil", "--mode", "lockstep", "--duration", str(duration),
                 "--params", "thruster.yaml", "--set", "riser.d_a=2e5", "--no-figures", "--out", str(out),
                 "--record", str(bag)], env, tmp_path / "hil.log")
    probe = Probe(env)
    seen: list[int] = []
    probe.node.create_subscription(WrenchStamped, c.COMMAND, lambda m: seen.append(m.header.stamp.nanosec), c.QOS_CONTROL)
    reporters: set[str] = set()
    probe.node.create_subscription(DiagnosticArray, c.DIAGNOSTICS, lambda m: reporters.update(s.name for s in m.status),
                                   c.QOS_DIAGNOSTICS)
    try:
        client = probe.client("controller")
        # the change once the controller has reported on /diagnostics (its first report comes a second of wall time
        # after it started), as a user tunes a running graph: not in the first moments after it joined, when its
        # /parameter_events publisher may not yet be matched with the recorder (volatile: the bag then misses the
        # change; seen once with the change 100 commands in, 0.2 s after the controller started,
        # docs/tune_controller.md)
        assert wait_for(lambda: (len(seen) >= 100 and "controller" in reporters) or hil.poll() is not None, 300,
                        probe.spin), (tmp_path / "hil.log").read_text()
        res = probe.result(client.set_parameters([Parameter(G + "kappa1", value=8.0e6)]), "set kappa1")
        assert res.results[0].successful, res.results[0].reason
        assert wait_for(lambda: hil.poll() is not None, 600, probe.spin), "riser-hil did not end"
    finally:
        stop(hil)
        probe.close()
    assert hil.returncode == 0, (tmp_path / "hil.log").read_text()[-3000:]
    logs = "".join(p.read_text(errors="replace") for p in (out / "logs").glob("*.log"))
    found = re.findall(r"tuning in force from the sample at t = ([0-9.]+) s: adaptive_inverse_hil.kappa1 "
                       r"4000000.0 -> 8000000.0", logs)
    assert len(found) == 1, logs[-3000:]
    k = round(float(found[0]) / 0.01)
    assert 0 < k < round(duration / 0.01) - 1, k  # within the run, not at its ends: the check below is not trivial
    params = load_params(["thruster.yaml"], ["riser.d_a=2e5"])
    sc = Scenario(params, duration)
    tuned = run(sc, tunings={k: sc.controller.tuning(merge(params, {G + "kappa1": 8.0e6}, "test"))})
    untuned = run(Scenario(params, duration))
    trace = read_trace(out / "trace.csv")
    for col in tuned.columns[1:]:
        assert np.array_equal(trace[col], tuned.column(col)), (col, np.max(np.abs(trace[col] - tuned.column(col))))
    assert not np.array_equal(trace["tau_d"], untuned.column("tau_d"))
    events = [deserialize_message(raw, ParameterEvent) for _, _, raw in rosbag2.open_bag(bag).messages(["/parameter_events"])]
    assert [(e.node, p.name, p.value.double_value) for e in events for p in e.changed_parameters] == \
        [("/controller", G + "kappa1", 8.0e6)]
