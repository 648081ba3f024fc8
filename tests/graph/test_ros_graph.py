"""The ROS 2 graph as real processes: message exchange, lockstep = headless, realtime pacing, watchdog,
clean shutdown, the colcon install layout, and what the launch file declares (run against stand-ins)."""
from __future__ import annotations

import ast
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np
import pytest

from helpers import params_with
from hil_checks import (COMMON_ARGS, EQUALITY_CASES, assert_reproduces_headless, checkpoint_stamp,
                        skip_unless_the_machine_keeps_time)
from host_cpu import cpu_times
from rosutil import REPO, node_cmd, pid_alive, ros_env, start, stop, wait_for, wardens_of
from riser_core.plant.actuator import Actuator
from riser_core.runs.outputs import read_trace
from riser_core.params import merge, to_ros_yaml

try:  # rclpy is pinned in requirements.lock: an install without it is broken, never a reason to skip
    import rclpy
except ImportError as exc:
    raise ImportError(f"rclpy (ros-rclpy, pinned in requirements.lock) cannot be imported: {exc}; "
                      "the environment is broken: rebuild it with `make venv`") from exc

HIL = [sys.executable, "-m", "riser_plant.bringup.hil"]


def riser_hil(tmp: Path, env: dict, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(HIL + list(args), env=env, capture_output=True, text=True, timeout=timeout, cwd=tmp)


@pytest.fixture
def ros_ctx(tmp_path, monkeypatch):
    """An rclpy context in this test process on the test's own domain."""
    env = ros_env(tmp_path)
    for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOG_DIR"):
        monkeypatch.setenv(key, env[key])
    rclpy.init(domain_id=int(env["ROS_DOMAIN_ID"]))
    yield env, None
    rclpy.shutdown()


@pytest.mark.parametrize("case", list(EQUALITY_CASES))
def test_lockstep_run_reproduces_the_headless_run_to_the_last_bit(tmp_path, case):
    """Both ways riser-hil starts its nodes give the headless numbers: exec'd as `python -m <module>` (the
    default; the paper's case) and forked from the warmed launcher (RISER_HIL_FORK=1; the HIL case)."""
    env = ros_env(tmp_path)
    if case == "thruster.yaml-10ms":
        env["RISER_HIL_FORK"] = "1"
    res = riser_hil(tmp_path, env, *COMMON_ARGS, *EQUALITY_CASES[case][0], "--out", str(tmp_path / "hil"))
    assert res.returncode == 0, res.stderr + res.stdout
    assert_reproduces_headless(tmp_path / "hil", case)


def test_a_controller_stalled_in_lockstep_past_the_watchdog_timeout_changes_nothing(tmp_path):
    """Lockstep waits for every thrust: a controller that stops answering for longer than hil.watchdog_timeout
    (SIGSTOP, as a loaded machine stalls a process for a second) leaves the run bit for bit the headless one,
    and the actuator's wall-clock watchdog, which acts only in realtime, puts no zero thrust into it; the
    controller, woken, reads the sensor messages queued meanwhile before it calls any sensor silent."""
    case = "thruster.yaml-10ms"
    env = ros_env(tmp_path)
    out = tmp_path / "hil"
    hil = start(HIL + [*COMMON_ARGS, *EQUALITY_CASES[case][0], "--out", str(out)], env, tmp_path / "hil.log")
    ckpt, plant_log = out / "controller.checkpoint.json", out / "logs" / "plant.log"
    try:
        assert wait_for(lambda: checkpoint_stamp(ckpt) >= 500_000_000 or hil.poll() is not None, 240), "no checkpoint at t >= 0.5 s"
        assert hil.poll() is None, (tmp_path / "hil.log").read_text()
        controller = json.loads((out / "logs" / "pids.json").read_text())["controller"]
        resent = plant_log.read_text().count("re-sending its sensors")  # sample 0's, while discovery went on
        os.kill(controller, signal.SIGSTOP)
        try:  # two re-sends of one sample: the plant has waited two hil.resend_timeout (1 s) > the 0.5 s watchdog
            assert wait_for(lambda: plant_log.read_text().count("re-sending its sensors") >= resent + 2, 60), \
                "the plant did not re-send a sample while the controller was stopped"
        finally:
            os.kill(controller, signal.SIGCONT)
        assert hil.wait(timeout=240) == 0, (tmp_path / "hil.log").read_text()
    finally:
        stop(hil)
    log = (out / "logs" / "backlash_actuator.log").read_text()
    assert "watchdog off (lockstep)" in log and "watchdog: no command" not in log
    # the controller's own stall is not a silence of its sensors: no stale episode, no sample answered safe
    controller_log = (out / "logs" / "controller.log").read_text()
    assert "input guard: no complete sample" not in controller_log, controller_log[-3000:]
    assert_reproduces_headless(out, case)


def test_the_three_nodes_exchange_stamped_messages(tmp_path, ros_ctx):
    from geometry_msgs.msg import PointStamped, WrenchStamped
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from riser_msgs_py import contract as c
    from riser_msgs_py import convert as cv
    from riser_msgs_py.node_utils import make_executor

    env, context = ros_ctx
    params = merge(params_with("control.controller=he2011", "control.period=0.002"),
                   {"hil.duration": 0.4, "hil.expected_monitors": 1}, "test")
    pfile = tmp_path / "params.yaml"
    pfile.write_text(to_ros_yaml(params))
    node = Node("probe")
    got = {"disp": {}, "cmd": {}, "thrust": {}, "state": []}
    subs = [node.create_subscription(PointStamped, c.SENSOR_DISPLACEMENT,
                                     lambda m: got["disp"].__setitem__(cv.stamp_ns(m.header.stamp), m.point.x),
                                     c.QOS_CONTROL),
            node.create_subscription(WrenchStamped, c.COMMAND, lambda m: got["cmd"].__setitem__(*cv.read_wrench(m)),
                                     c.QOS_CONTROL),
            node.create_subscription(WrenchStamped, c.THRUST, lambda m: got["thrust"].__setitem__(*cv.read_wrench(m)),
                                     c.QOS_CONTROL)]
    ex = make_executor()
    ex.add_node(node)
    procs = [start(node_cmd("riser_plant.plant_node", pfile), env, tmp_path / "plant.log"),
             start(node_cmd("riser_plant.drivers.backlash_actuator", pfile, "-p", "use_sim_time:=true"), env, tmp_path / "act.log"),
             start(node_cmd("riser_controller.controller_node", pfile), env, tmp_path / "ctrl.log")]
    try:
        # the plant starts when this probe subscribes to its state: do that once the other subscriptions match
        assert wait_for(lambda: all(s.get_publisher_count() > 0 for s in subs), 60, lambda: ex.spin_once(timeout_sec=0.05))
        # a monitor (hil.expected_monitors counts them) subscribes to every monitoring topic
        from nav_msgs.msg import Path as PathMsg

        node.create_subscription(JointState, c.CONTROLLER_STATE, lambda m: None, c.QOS_MONITOR)
        node.create_subscription(PathMsg, c.PROFILE, lambda m: None, c.QOS_MONITOR)
        node.create_subscription(JointState, c.PLANT_METRICS, lambda m: None, c.QOS_LATCHED)
        node.create_subscription(JointState, c.PLANT_STATE, lambda m: got["state"].append(cv.read_joint_state(m)),
                                 c.QOS_MONITOR)
        done = wait_for(lambda: any(st["sample"] == 200 for st in got["state"]), 60, lambda: ex.spin_once(timeout_sec=0.05))
        # the last sample of each topic, before any writer is stopped (a sample still being repaired is lost with
        # its writer); each topic has one writer, whose samples arrive in order: its last means all before it
        drained = wait_for(lambda: all(398_000_000 in got[k] for k in ("disp", "cmd", "thrust")), 30,
                           lambda: ex.spin_once(timeout_sec=0.05))
    finally:
        stop(*procs)
        ex.shutdown()
        node.destroy_node()
    assert done, (tmp_path / "plant.log").read_text()
    assert drained, {k: max(got[k], default=None) for k in ("disp", "cmd", "thrust")}
    stamps = sorted(got["cmd"])
    # stamped with simulation time, one per 2 ms sample, to the end of the 0.4 s run
    assert stamps[-1] == 398_000_000 and np.all(np.diff(stamps) == 2_000_000)
    assert len(stamps) >= 150  # the probe may join a few samples late (discovery), never in the middle
    common = [ns for ns in stamps if ns in got["thrust"] and ns in got["disp"]]
    assert common == stamps
    # the actuator applies the true backlash to the command sequence, sample by sample
    act = Actuator(1.0, 3.0e6)
    act.state[0] = got["thrust"][stamps[0]]
    expected = [act.update(got["cmd"][ns]) for ns in stamps]
    assert np.allclose([got["thrust"][ns] for ns in stamps], expected, rtol=0, atol=1e-6)
    assert len(set(expected)) > 10  # the backlash output moved: the check above is not trivial
    assert got["state"][-1]["sample"] == 200 and got["state"][0]["sample"] <= 25


def test_realtime_counts_late_samples_instead_of_waiting(tmp_path):
    env = ros_env(tmp_path)
    # rtf 200: a 1 ms sample lasts 5 us of wall time, far below the loop latency: nearly every sample is late
    res = riser_hil(tmp_path, env, "--mode", "realtime", "--rtf", "200", "--controller", "he2011", "--control-period",
                    "0.001", "--duration", "4", "--no-figures", "--out", str(tmp_path / "rt"))
    assert res.returncode == 0, res.stderr
    assert "late samples" in res.stdout
    late = int(res.stdout.split("late samples ")[1].split(",")[0])
    assert late > 2000  # of 4000 samples: counted, never waited for
    trace = read_trace(tmp_path / "rt" / "trace.csv")
    assert trace["t"][-1] == pytest.approx(4.0)


@pytest.mark.timing
def test_realtime_closes_its_samples_on_time_at_rtf_1(tmp_path):
    """Pacing, checked by counts and stamps, not by the test's clock. At rtf 1 a 10 ms sample is ten times the
    loop's round trip (p50 0.7 ms, p99 1.5 ms on the 2-core VM): a plant that wakes at its instants closes almost
    every sample with its thrust in (0-0.23 % late there). One that runs well ahead of its instants closes
    samples before their thrust arrives (10x ahead: 84-97 % late), one that wakes a period late closes two at
    once, the first unanswered (50 % late). A run ahead by less than the round-trip margin (2x) answers in time
    and is not seen here: only a wall clock sees it (bench/hil.py measures the pacing rate). The test above
    shows the plant never waits for a thrust. A stall of the machine (seen: 158 late samples of 300 in the
    suite's timing phase on a VM whose neighbours took the cores) is one run of consecutive late samples, which
    the plant reports as its longest run: the late samples outside it are what pacing decides, and mispacing
    spreads them over the whole run."""
    env = ros_env(tmp_path)
    before = cpu_times()
    res = riser_hil(tmp_path, env, "--mode", "realtime", "--rtf", "1", "--controller", "he2011", "--control-period",
                    "0.01", "--duration", "3", "--no-figures", "--out", str(tmp_path / "rt"))
    assert res.returncode == 0, res.stderr
    log = (tmp_path / "rt" / "logs" / "plant.log").read_text()
    assert "run complete: t = 3 s, 300 samples, late " in log
    late, longest = map(int, re.search(r"300 samples, late (\d+) \(longest run (\d+)\)", log).groups())
    summary = json.loads((tmp_path / "rt" / "summary.json").read_text())
    assert summary["hil"]["plant"]["samples"] == 300 and summary["hil"]["plant"]["late_samples"] == late
    print(f"late samples {late} of 300, the longest run {longest}")
    skip_unless_the_machine_keeps_time(summary, 0.01, "pacing at rtf 1", before)
    # apart from one stall of the machine (up to 2 s), a fifth of the samples late at most (quiet: 0-16 in all);
    # mispacing is far past it (10x ahead: 127 outside the longest run; a period behind: 143, every other sample)
    assert late - longest < 60 and longest < 200, (late, longest)
    trace = read_trace(tmp_path / "rt" / "trace.csv")  # every output period received, stamped in simulation time
    assert np.array_equal(trace["t"], np.arange(61) * 50_000_000 / 1e9)
    assert summary["metrics"]["duration"] == 3.0


def test_actuator_watchdog_and_lifecycle(tmp_path, ros_ctx):
    """Checked on stamps, counts and the log, never on the test's clock: the actuator stamps an answer with its
    command's stamp (here k ms) and a watchdog zero with its own clock (no use_sim_time: ROS time, ~1.7e18 ns),
    so every message says which it is; one publisher delivers them to the probe reliably and in order."""
    from geometry_msgs.msg import WrenchStamped
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState
    from rclpy.duration import Duration
    from rclpy.node import Node

    from riser_msgs_py import contract as c
    from riser_msgs_py import convert as cv
    from riser_msgs_py.node_utils import make_executor

    env, context = ros_ctx
    # long against the stalls of a loaded 2-core machine (seen: most of a second): a stall of the actuator or of
    # this probe longer than the timeout while commands flow is silence to the watchdog, and its zero is right
    timeout = 2.0
    timeout_ns = int(timeout * 1e9)
    pfile = tmp_path / "params.yaml"
    # this probe is the command source: arbitration off ("" = any publisher; test_arbitration.py tests it)
    pfile.write_text(to_ros_yaml(merge(params_with(), {"hil.mode": "realtime", "hil.watchdog_timeout": timeout,
                                                       "hil.command_source": ""},
                                       "test")))
    act = start(node_cmd("riser_plant.drivers.backlash_actuator", pfile), env, tmp_path / "act.log")
    node = Node("probe")
    thrust: list[tuple[int, float]] = []
    node.create_subscription(WrenchStamped, c.THRUST, lambda m: thrust.append(cv.read_wrench(m)), c.QOS_CONTROL)
    pub = node.create_publisher(WrenchStamped, c.COMMAND, c.QOS_CONTROL)
    ex = make_executor()
    ex.add_node(node)
    spin = lambda: ex.spin_once(timeout_sec=0.05)  # noqa: E731
    sent: set[int] = set()
    model = Actuator(1.0, 3.0e6)  # the true backlash of paper.yaml (B = 3e6 N), to predict every answer

    def is_zero(msg: tuple[int, float]) -> bool:  # a watchdog message: stamped by the actuator's clock
        return msg[0] not in sent

    def command(ms: int, gamma: float) -> tuple[int, float]:
        """Send a command, wait for its answer (the first thrust with its stamp after now); returns it."""
        ns, start_at = ms * 1_000_000, len(thrust)
        sent.add(ns)
        pub.publish(cv.wrench_msg(gamma, ns))
        assert wait_for(lambda: any(t[0] == ns for t in thrust[start_at:]), 10, spin), f"no answer to {ms} ms"
        return next(t for t in thrust[start_at:] if t[0] == ns)

    cli = node.create_client(ChangeState, "/backlash_actuator/change_state")

    def transition(tid: int) -> None:
        fut = cli.call_async(ChangeState.Request(transition=Transition(id=tid)))
        assert wait_for(fut.done, 10, spin) and fut.result().success

    try:
        assert wait_for(lambda: pub.get_subscription_count() > 0 and node.count_publishers(c.THRUST) > 0, 30, spin)
        # no command yet: the watchdog already commands zero thrust
        assert wait_for(lambda: bool(thrust), 10 * timeout + 10, spin)
        assert is_zero(thrust[0]) and thrust[0][1] == 0.0 and thrust[0][0] > 10**18
        # commands flowing: each answered once, with its stamp, through the backlash from zero (the play was
        # reset by the watchdog); a re-sent stamp is answered again but not applied
        expected = [(ms * 1_000_000, model.update(g)) for ms, g in ((1, 5.0e6), (2, 6.0e6), (3, 6.0e6))]
        assert expected == [(1_000_000, 2.0e6), (2_000_000, 3.0e6), (3_000_000, 3.0e6)]
        first = command(1, 5.0e6)
        begin = thrust.index(first)
        # the thruster's arithmetic is plain Python (riser_core.jitable): the answering process never loaded numba
        maps = Path(f"/proc/{act.pid}/maps").read_text()
        assert "llvmlite" not in maps, "the actuator process loaded numba's LLVM (llvmlite) to answer commands"
        command(2, 6.0e6)
        command(3, 6.0e6)
        assert command(2, 9.0e6) == (2_000_000, 3.0e6)  # answered with the thrust in force, 9e6 not applied
        expected.append((2_000_000, 3.0e6))
        # one command about every 10 ms, each after the previous answer, for 3 watchdog periods of the test's
        # clock (the stimulus has to outlast the timeout; nothing is asserted on time): a watchdog firing while
        # commands flow would put a clock-stamped zero among the answers, and reset the play
        ms, stop_at = 3, time.monotonic() + 3 * timeout
        while time.monotonic() < stop_at or ms < 50:
            ms += 1
            gamma = 6.0e6 + 4.0e6 * np.sin(0.05 * ms)  # moves the play both ways
            expected.append((ms * 1_000_000, model.update(gamma)))
            command(ms, gamma)
            pace = time.monotonic() + 0.01  # the stimulus's rate (events are processed meanwhile), not a wait
            while time.monotonic() < pace:
                ex.spin_once(timeout_sec=max(0.0, pace - time.monotonic()))
        ms += 1
        expected.append((ms * 1_000_000, model.update(1.0e7)))  # ends at 7e6, far from the zero a reset gives
        end = thrust.index(command(ms, 1.0e7))
        assert expected[-1][1] == 7.0e6
        assert thrust[begin:end + 1] == expected  # no zero, nothing missing, nothing twice, every value right
        # silence: the watchdog commands zero, once per timeout, with clock stamps at least a timeout apart
        # (the actuator's clock; a slow machine only makes them further apart)
        assert wait_for(lambda: sum(map(is_zero, thrust[end:])) >= 2, 20 * timeout + 10, spin)
        zeros = [t for t in thrust[end:] if is_zero(t)]
        assert thrust[end + 1:] == zeros and all(v == 0.0 for _, v in zeros)
        assert np.all(np.diff([ns for ns, _ in zeros]) >= timeout_ns), zeros
        # commands resume: the play restarted from zero (5e6 from 7e6 would hold 7e6)
        ms += 1
        model.state[0] = 0.0
        assert command(ms, 5.0e6) == (ms * 1_000_000, model.update(5.0e6)) == (ms * 1_000_000, 2.0e6)
        # lifecycle: deactivated, a command is ignored, not applied; activated again, the next one is answered
        transition(Transition.TRANSITION_DEACTIVATE)
        ms += 1
        ignored = ms * 1_000_000
        sent.add(ignored)
        pub.publish(cv.wrench_msg(2.0e7, ignored))  # applied, it would leave the play at 1.7e7
        # taken in while inactive (a sample repaired after the activation request would reach an active driver)
        assert pub.wait_for_all_acked(Duration(seconds=30)), "the driver did not take the command sent while inactive"
        transition(Transition.TRANSITION_ACTIVATE)
        ms += 1
        # from 2e6 (or 0, if a watchdog zero came first) 1e7 gives 7e6; after the ignored 2e7 it would give 1.3e7
        assert command(ms, 1.0e7) == (ms * 1_000_000, 7.0e6)
        assert ignored not in [t[0] for t in thrust]
    finally:
        stop(act)
        ex.shutdown()
        node.destroy_node()
    log = (tmp_path / "act.log").read_text()
    assert f"watchdog: no command for {timeout:g} s, zero thrust" in log and "commands resumed" in log


def _simulated(progress: Path) -> float:
    """The latest simulated time riser-hil reports having received ("  simulated   1.23 / ..."), 0 before any."""
    text = progress.read_text() if progress.exists() else ""
    return max([float(line.split()[1]) for line in text.splitlines() if line.strip().startswith("simulated ")],
               default=0.0)


def test_stopping_the_launcher_leaves_no_process_behind(tmp_path):
    env = ros_env(tmp_path)
    env["RISER_HIL_FORK"] = "1"  # the nodes forked: their parent and names checked below
    out = tmp_path / "run"
    progress = tmp_path / "riser-hil.stderr"
    with open(progress, "w") as fh:
        proc = subprocess.Popen(HIL + ["--controller", "he2011", "--control-period", "0.001", "--duration", "600",
                                       "--no-figures", "--out", str(out)], env=env, stdout=subprocess.DEVNULL,
                                stderr=fh, cwd=tmp_path)
    try:
        assert wait_for(lambda: (out / "logs" / "plant.log").exists()
                        and "graph connected" in (out / "logs" / "plant.log").read_text(), 120)
        pids = json.loads((out / "logs" / "pids.json").read_text())
        assert set(pids) == {"plant", "backlash_actuator", "controller"}
        assert all(pid_alive(p) for p in pids.values())
        # forked by the launcher (riser_plant/bringup/forked.py): its own children, named after their nodes
        for name, pid in pids.items():
            assert Path(f"/proc/{pid}/comm").read_text().strip() == name[:15]
            assert int(Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[1]) == proc.pid
        # interrupt once riser-hil has received rows up to t = 0.1 s (its progress line), not after a fixed time
        assert wait_for(lambda: _simulated(progress) >= 0.1 or proc.poll() is not None, 300), progress.read_text()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    stderr = progress.read_text()
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr
    assert not [n for n, p in pids.items() if pid_alive(p)]
    assert wait_for(lambda: not wardens_of(tmp_path), 10), "the run's warden outlived its launcher's stop"
    # what was received before the interrupt is written: every output period from 0 on (stamps), no gap
    t = read_trace(out / "trace.csv")["t"]
    assert len(t) >= 3 and np.array_equal(t, np.arange(len(t)) * 50_000_000 / 1e9), t


def test_a_killed_launcher_takes_its_nodes_with_it(tmp_path):
    """riser-hil SIGKILLed (no chance to stop anything): every node it started gets SIGTERM from the kernel
    (PR_SET_PDEATHSIG) and ends, instead of publishing on the domain with no launcher; one that did not would be
    SIGKILLed by the run's warden 10 s later. The warden ends with the nodes. The nodes forked (RISER_HIL_FORK=1),
    the case with a warden."""
    env = ros_env(tmp_path)
    env["RISER_HIL_FORK"] = "1"
    out = tmp_path / "run"
    proc = start(HIL + ["--controller", "he2011", "--control-period", "0.01", "--mode", "realtime", "--duration",
                        "600", "--no-figures", "--out", str(out)], env, tmp_path / "riser-hil.log")
    try:
        assert wait_for(lambda: (out / "logs" / "plant.log").exists()
                        and "graph connected" in (out / "logs" / "plant.log").read_text(), 120), \
            (tmp_path / "riser-hil.log").read_text()[-2000:]
        pids = json.loads((out / "logs" / "pids.json").read_text())
        assert set(pids) == {"plant", "backlash_actuator", "controller"} and all(map(pid_alive, pids.values()))
    finally:
        proc.kill()
        proc.wait(timeout=10)
    wait_for(lambda: not any(map(pid_alive, pids.values())), 30)
    survivors = {n: p for n, p in pids.items() if pid_alive(p)}
    for pid in survivors.values():  # this test's own nodes (riser-hil started them for it): never left running
        os.kill(pid, signal.SIGKILL)
    assert not survivors, f"nodes still running 30 s after their launcher was killed: {survivors}"
    assert wait_for(lambda: not wardens_of(tmp_path), 10), "the run's warden outlived the nodes it guards"


@pytest.fixture(scope="module")
def colcon_install(tmp_path_factory):
    colcon = shutil.which("colcon") or str(Path(sys.executable).parent / "colcon")
    if not Path(colcon).exists():  # pinned in requirements.lock: missing means a broken install, not a skip
        pytest.fail(f"colcon (colcon-common-extensions, pinned in requirements.lock) is not installed: neither on "
                    f"PATH nor at {colcon}; rebuild the environment with `make venv`", pytrace=False)
    ws = tmp_path_factory.mktemp("ws")
    env = dict(os.environ, AMENT_PREFIX_PATH=str(Path(sys.prefix)))
    res = subprocess.run([colcon, "build", "--base-paths", str(REPO / "riser_msgs_py"), str(REPO / "riser_plant"),
                          str(REPO / "riser_controller"), "--build-base", str(ws / "build"), "--install-base",
                          str(ws / "install")], cwd=ws, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "3 packages finished" in res.stdout
    return ws / "install"


def test_colcon_install_layout(colcon_install):
    for pkg, exes in (("riser_plant", ("plant", "backlash_actuator", "riser-hil", "riser-twin")), ("riser_controller", ("controller",))):
        for exe in exes:
            path = colcon_install / pkg / "lib" / pkg / exe
            assert path.exists() and os.access(path, os.X_OK), path
        assert (colcon_install / pkg / "share" / pkg / "package.xml").exists()
        assert (colcon_install / pkg / "share" / "ament_index" / "resource_index" / "packages" / pkg).exists()
        # the installed parameter file is the single source, byte for byte
        for name in ("paper.yaml", "thruster.yaml"):
            assert (colcon_install / pkg / "share" / pkg / "config" / name).read_bytes() == \
                (REPO / "src" / "riser_core" / "config" / name).read_bytes()
    assert (colcon_install / "riser_msgs_py" / "share" / "ament_index" / "resource_index" / "packages" / "riser_msgs_py").exists()
    assert (colcon_install / "riser_plant" / "share" / "riser_plant" / "launch" / "hil.launch.py").exists()
    # every sub-package of the sources is installed (setup.py finds them: a hand-kept list misses a new one)
    for pkg in ("riser_msgs_py", "riser_plant", "riser_controller"):
        site = next(colcon_install.glob(f"{pkg}/lib/python3*/site-packages"))
        for init in (REPO / pkg / pkg).rglob("__init__.py"):
            rel = init.relative_to(REPO / pkg)
            assert (site / rel).exists(), f"{rel} is missing from the colcon install of {pkg}"


def test_installed_executable_starts_where_ros2_run_looks(colcon_install, tmp_path):
    env = ros_env(tmp_path)
    site = [str(p) for p in sorted(colcon_install.glob("*/lib/python3*/site-packages"))]
    env["PYTHONPATH"] = os.pathsep.join(site + [env.get("PYTHONPATH", "")])
    env["AMENT_PREFIX_PATH"] = os.pathsep.join([str(colcon_install / p) for p in ("riser_msgs_py", "riser_plant",
                                                                                    "riser_controller")] + [sys.prefix])
    exe = colcon_install / "riser_controller" / "lib" / "riser_controller" / "controller"
    config = colcon_install / "riser_controller" / "share" / "riser_controller" / "config" / "paper.yaml"
    proc = start([str(exe), "--ros-args", "--params-file", str(config), "-p", "control.controller:=he2011",
                  "-p", "control.period:=0.01"], env, tmp_path / "ctrl.log")
    try:
        ok = wait_for(lambda: "controller he2011 at 0.01 s" in (tmp_path / "ctrl.log").read_text(), 60)
    finally:
        stop(proc)
    assert ok, (tmp_path / "ctrl.log").read_text()
    assert proc.returncode == 0


def _load_launch_description(name: str = "hil.launch.py"):
    """Execute launch/<name> with stand-ins for `launch`/`launch_ros` (not installable from PyPI)."""
    created = []

    class Recorder:
        def __init__(self, *args, **kwargs):
            self.args, self.kwargs = args, kwargs
            created.append(self)

    class LaunchConfiguration(Recorder):
        pass

    fake = {
        "launch": types.SimpleNamespace(LaunchDescription=lambda items: list(items)),
        "launch.actions": types.SimpleNamespace(DeclareLaunchArgument=Recorder),
        "launch.substitutions": types.SimpleNamespace(LaunchConfiguration=LaunchConfiguration),
        "launch_ros.actions": types.SimpleNamespace(Node=Recorder),
        "ament_index_python.packages": types.SimpleNamespace(get_package_share_directory=lambda p: f"/share/{p}"),
    }
    source = (REPO / "riser_plant" / "launch" / name).read_text()
    ast.parse(source)
    saved = {k: sys.modules.get(k) for k in fake}
    sys.modules.update(fake)
    try:
        scope: dict = {}
        exec(compile(source, name, "exec"), scope)
        return scope["generate_launch_description"](), scope
    finally:
        for k, v in saved.items():
            if v is None:
                sys.modules.pop(k, None)
            else:
                sys.modules[k] = v


def test_launch_file_run_against_launch_stand_ins_declares_the_riser_hil_graph(colcon_install):
    """launch and launch_ros are not on PyPI at a Jazzy version (checked: no ros-launch / launch-ros wheels; the
    PyPI `launch` is an unrelated 2017 package), so hil.launch.py is executed against recording stand-ins: this
    checks what it declares (nodes, packages, executables, parameters, prefix), not that ros2 launch starts it."""
    from riser_plant.graph import NODES

    items, scope = _load_launch_description()
    nodes = [i for i in items if "executable" in i.kwargs]
    by_name = {n.kwargs["name"]: n.kwargs for n in nodes}
    assert set(by_name) == set(NODES)
    for name, (module, extra) in NODES.items():
        kw = by_name[name]
        # the executable exists in the install layout, under the package the launch file names
        assert (colcon_install / kw["package"] / "lib" / kw["package"] / kw["executable"]).exists()
        assert module.split(".")[0] == kw["package"]
        paper, params_file, overrides, launch_extra = kw["parameters"]
        assert paper == "/share/riser_plant/config/paper.yaml"  # the installed single source
        assert launch_extra == extra  # use_sim_time for the actuator, as riser-hil passes it
        assert set(overrides) == {"hil.mode", "control.controller", "control.period", "hil.duration"}
        assert kw["prefix"].args == ("node_prefix",)  # e.g. node_prefix:="chrt -f 20", as riser-hil --rt-priority
    declared = {a.args[0]: a.kwargs.get("default_value") for a in items if "executable" not in a.kwargs}
    assert declared["node_prefix"] == ""  # untuned unless asked for
    # the HIL scenario by default, as riser-hil: thruster.yaml after paper.yaml, adaptive_inverse_hil at 10 ms
    assert declared["params_file"] == "/share/riser_plant/config/thruster.yaml"
    assert (declared["controller"], declared["control_period"]) == ("adaptive_inverse_hil", "0.01")
    assert (colcon_install / "riser_plant" / "share" / "riser_plant" / "config" / "thruster.yaml").exists()
    assert (colcon_install / "riser_plant" / "share" / "riser_plant" / "config" / "paper.yaml").exists()


def test_twin_launch_file_starts_riser_twin_with_the_hil_launch_parameters(colcon_install):
    """twin.launch.py (stand-ins, as above): one process, the installed riser-twin, no node name (it would rename
    all three nodes), the same parameters and arguments as hil.launch.py; riser-twin itself builds the nodes of
    riser-hil's NODES with their extras."""
    from riser_plant.bringup.twin import node_table

    items, _ = _load_launch_description("twin.launch.py")
    hil_items, _ = _load_launch_description("hil.launch.py")
    nodes = [i for i in items if "executable" in i.kwargs]
    assert len(nodes) == 1
    kw = nodes[0].kwargs
    assert (kw["package"], kw["executable"]) == ("riser_plant", "riser-twin") and "name" not in kw
    assert (colcon_install / "riser_plant" / "lib" / "riser_plant" / "riser-twin").exists()
    paper, params_file, overrides = kw["parameters"]
    hil_kw = next(i for i in hil_items if "executable" in i.kwargs).kwargs
    assert [paper, params_file.args, overrides.keys()] == [hil_kw["parameters"][0], hil_kw["parameters"][1].args,
                                                            hil_kw["parameters"][2].keys()]
    assert kw["prefix"].args == ("node_prefix",)
    declared = lambda its: {a.args[0]: a.kwargs.get("default_value") for a in its if "executable" not in a.kwargs}  # noqa: E731
    assert declared(items) == declared(hil_items)
    from riser_plant.graph import NODES

    assert [(name, extra) for name, _, extra in node_table()] == [(n, e) for n, (_, e) in NODES.items()]


def test_structural_parameters_are_read_only_on_a_running_node(tmp_path, ros_ctx):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rclpy.node import Node

    from riser_msgs_py.node_utils import make_executor

    env, _ = ros_ctx
    proc = start(node_cmd("riser_controller.controller_node", None, "-p", "control.period:=0.01"), env,
                 tmp_path / "ctrl.log")
    node = Node("probe")
    ex = make_executor()
    ex.add_node(node)
    spin = lambda: ex.spin_once(timeout_sec=0.05)  # noqa: E731
    try:
        cli = node.create_client(SetParameters, "/controller/set_parameters")
        assert cli.wait_for_service(timeout_sec=30)
        value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=1.0e7)  # the model is built from it
        fut = cli.call_async(SetParameters.Request(parameters=[Parameter(name="riser.EI", value=value)]))
        assert wait_for(fut.done, 10, spin)
        result = fut.result().results[0]
    finally:
        stop(proc)
        ex.shutdown()
        node.destroy_node()
    assert not result.successful
    assert "read-only" in result.reason and "riser.EI" in result.reason, result.reason
