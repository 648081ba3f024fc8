"""A running `controller` node (its own process) fed hand-made sensor samples: NaN and inf values, a re-sent and
an out-of-order stamp, a silent shear gauge, then silence; checked on the commands it publishes, its log and
/diagnostics. The expected commands come from riser_core (Controller + InputGuard, tested in test_guards.py)
and from the safe-command rule written out here."""
from __future__ import annotations

import itertools
import math
import os

import pytest

from helpers import params_with
from rosutil import node_cmd, ros_env, start, stop, wait_for
from riser_core.control.controllers import Controller
from riser_core.control.guards import GuardConfig, InputGuard, Verdict, bridge_gap
from riser_core.params import to_ros_yaml

rclpy = pytest.importorskip("rclpy")  # pinned in the lock; the ROS tests of this repository need it

_domains = itertools.count()
PERIOD_NS = 10_000_000
RATE = 2.0e7  # ramp rate [N/s]: the safe command visibly falls within a few samples


def guard_env(tmp) -> dict:
    """ros_env on this file's own domains (215-219)."""
    env = ros_env(tmp)
    env["ROS_DOMAIN_ID"] = str(215 + (os.getpid() + next(_domains)) % 5)
    return env


def signals(k: int) -> tuple[float, float, float]:
    t = k * PERIOD_NS / 1e9
    return 2.0 + 0.3 * math.sin(0.9 * t), 1e-3 * math.cos(0.4 * t) + 2e-3, -1e-7 * (1.0 + 0.5 * math.sin(0.3 * t))


def test_bad_samples_never_reach_the_law_and_the_controller_holds_then_resumes(tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PointStamped, Vector3Stamped, WrenchStamped
    from rclpy.node import Node

    from riser_msgs_py import contract as c
    from riser_msgs_py import convert as cv
    from riser_msgs_py import diagnostics as dg
    from riser_msgs_py.node_utils import make_executor

    env = guard_env(tmp_path)
    params = params_with("control.controller=adaptive_inverse_hil", "control.period=0.01", "thruster.tau_max=2e6",
                         "thruster.rate_max=1e6", "hil.mode=realtime", "guard.safe_command=ramp",
                         f"guard.ramp_rate={RATE}", "guard.stale_timeout=1.0")
    pfile = tmp_path / "params.yaml"
    pfile.write_text(to_ros_yaml(params))
    # the oracle: the core's controller and guard, driven as controller_node drives them
    ctrl = Controller("adaptive_inverse_hil", params, 0.01)
    guard = InputGuard(GuardConfig.from_params(params, PERIOD_NS))

    def expect(k: int, y: tuple[float, float, float]) -> float:
        v = guard.check(k * PERIOD_NS, *y, 0.0)
        if not v.accept:
            return guard.answer(k * PERIOD_NS, v)
        bridge_gap(ctrl.kind, ctrl.gains, ctrl.state, *y, v.gap)
        gamma = ctrl.update(*y)
        guard.commanded(k * PERIOD_NS, gamma)
        return gamma

    rclpy.init(domain_id=int(env["ROS_DOMAIN_ID"]))
    node = Node("sensor_probe")
    cmds: list[tuple[int, float, str]] = []
    diags: list[dict] = []
    node.create_subscription(WrenchStamped, c.COMMAND,
                             lambda m: cmds.append((*cv.read_wrench(m), m.header.frame_id)), c.QOS_CONTROL)
    node.create_subscription(DiagnosticArray, dg.DIAGNOSTICS,
                             lambda m: diags.extend(dg.read_status(s) for s in m.status if s.name == "controller"),
                             dg.QOS_DIAGNOSTICS)
    pubs = [node.create_publisher(PointStamped, c.SENSOR_DISPLACEMENT, c.QOS_CONTROL),
            node.create_publisher(Vector3Stamped, c.SENSOR_SLOPE, c.QOS_CONTROL),
            node.create_publisher(Vector3Stamped, c.SENSOR_SHEAR, c.QOS_CONTROL)]
    ex = make_executor()
    ex.add_node(node)
    spin = lambda: ex.spin_once(timeout_sec=0.02)  # noqa: E731
    proc = start(node_cmd("riser_controller.controller_node", pfile), env, tmp_path / "ctrl.log")

    def send(k: int, y, sensors=(0, 1, 2), wait: bool = True) -> tuple[int, float, str] | None:
        """Publish sample k's sensors (those listed); wait for the first command with its stamp after now."""
        ns, at = k * PERIOD_NS, len(cmds)
        msgs = (cv.displacement_msg(y[0], ns), cv.slope_msg(y[1], ns), cv.shear_msg(y[2], 1.5e7, ns))
        for i in sensors:
            pubs[i].publish(msgs[i])
        if not wait:
            return None
        assert wait_for(lambda: any(m[0] == ns for m in cmds[at:]), 20, spin), f"no command for sample {k}"
        return next(m for m in cmds[at:] if m[0] == ns)

    try:
        assert wait_for(lambda: all(p.get_subscription_count() > 0 for p in pubs) and node.count_publishers(c.COMMAND) > 0
                        and node.count_publishers(dg.DIAGNOSTICS) > 0, 60, spin), (tmp_path / "ctrl.log").read_text()
        got: dict[int, float] = {}
        for k in range(20):  # good samples: the law runs
            ns, gamma, frame = send(k, signals(k))
            assert gamma == expect(k, signals(k)) and frame == "controller"
        g19 = guard.last_good_command
        assert abs(g19) > 1e4  # a command worth holding: the checks below are not trivial
        # NaN in the slope, inf in the displacement: the safe command (ramp from g19 at RATE from sample 20)
        for k, y in ((20, (signals(20)[0], math.nan, signals(20)[2])), (21, (math.inf, *signals(21)[1:]))):
            got[k] = send(k, y)[1]
            assert got[k] == expect(k, y) == math.copysign(max(0.0, abs(g19) - RATE * (k - 20) * 0.01), g19)
        # sample 21 re-sent with good values (a duplicate): the command already sent for it
        assert send(21, signals(21))[1] == expect(21, signals(21)) == got[21]
        got[22] = send(22, signals(22))[1]  # good input again: the law resumes, differences bridged over 3 periods
        assert got[22] == expect(22, signals(22)) != got[21]
        assert send(15, signals(15))[1] == expect(15, signals(15)) == got[22]  # late: the command in force
        for k in range(23, 30):
            got[k] = send(k, signals(k))[1]
            assert got[k] == expect(k, signals(k))
        # the shear gauge falls silent: samples 30-39 stay incomplete; once no sample has completed for the stale
        # timeout (wall) each is answered with the safe command, ramped from the command in force at sample 30
        g29 = guard.last_good_command
        assert g29 == got[29]
        for k in range(30, 40):
            ns, gamma, _ = send(k, signals(k), sensors=(0, 1))
            if k == 30:
                # the reference guard's time: awake, checking every check period, until the silence is stale
                assert any(guard.check_stale(i * guard.cfg.check_period, ns) for i in range(1, 10))
            assert gamma == guard.answer(ns, Verdict(False, "stale", 0)), k
            assert gamma == math.copysign(max(0.0, abs(g29) - RATE * (k - 30) * 0.01), g29), k
        # the gauge is back. Its first message comes after sample 40 has been answered (safe command: a dead
        # sensor's next message cannot be told from one in flight): the test sends it only once that answer is in,
        # three writers' messages having no set order; sample 41 completes and the law runs, its differences
        # bridged over 12 periods
        ns, gamma, _ = send(40, signals(40), sensors=(0, 1))
        assert gamma == guard.answer(ns, Verdict(False, "stale", 0))
        send(40, signals(40), sensors=(2,), wait=False)
        assert send(41, signals(41))[1] == expect(41, signals(41))
        assert math.isfinite(ctrl.state.sum())
        # then nothing at all: a stale episode is reported; there is no sample to answer
        at, seen = len(cmds), len(diags)
        assert wait_for(lambda: any(d["values"].get("guard.state") == "stale" and d["values"]["guard.accepted"] == "29"
                                    for d in diags[seen:]), 20, spin), diags[-1:]
        assert len(cmds) == at
        final = diags[-1]["values"]
        counts = {k: final[f"guard.{k}"] for k in ("nonfinite", "out_of_order", "duplicate", "safe_answers", "accepted")}
        assert counts == {"nonfinite": "2", "out_of_order": "1", "duplicate": "1", "safe_answers": "13", "accepted": "29"}
        # two silences: the gauge's and the end (a loaded machine may add one while the probe itself starts up)
        assert int(final["guard.stale"]) >= 2
        assert any(d["level"] == dg.WARN and "input guard" in d["message"] for d in diags)
        assert diags[-1]["level"] == dg.WARN
    finally:
        stop(proc)
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown()
    log = (tmp_path / "ctrl.log").read_text()
    assert log.count("input guard: a NaN or inf sensor value at t = 0.200000 s: ramping the command to 0") == 1
    assert "inputs good again at t = 0.220000 s after 2 sample(s) held out of the law (nonfinite); gap 3" in log
    assert "input guard: an out-of-order stamp at t = 0.150000 s" in log
    assert "input guard: no complete sample for 1 s at t = 0.300000 s" in log
    assert "inputs good again at t = 0.410000 s after 11 sample(s) held out of the law (stale); gap 12" in log
    assert "Traceback" not in log and "Exception in" not in log
