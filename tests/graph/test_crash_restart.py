"""Diagnostics, crash and restart on real processes: /diagnostics from every node of a riser-hil run, recorded in its
bag; the controller SIGKILLed mid-run in realtime mode, the actuator's watchdog taking the thrust to zero
(reported as ERROR), the plant running on, a restarted controller resuming its checkpoint; a recorder
stopped by SIGTERM closing a complete bag.

One realtime riser-hil run (adaptive_inverse_hil at 10 ms, thruster.yaml) is shared by the tests of the
module; the test ends it with SIGINT once the restarted controller has run for 1.2 s of simulation time, so
the run's length adapts to how fast the machine starts processes (deadlines only, no wall-time asserts).
ROS domains 225-226."""
from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from bag_helpers import VENV_BIN, ros_env, ros_node, start, stop
from hil_checks import checkpoint_stamp
from rosutil import pid_alive
from riser_plant import rosbag2

pytest.importorskip("rclpy")

NODES = ("plant", "backlash_actuator", "controller", "recorder")
KILL_AT = 1.5  # simulated seconds before the controller is killed
AFTER = 1.2  # simulated seconds the restarted controller must run before the run is ended
ESTIMATES = ("lambda_hat", "D_hat", "T_hat", "EI_hat", "d_a_hat", "m_hat")


def wait_until(predicate, timeout: float, what: str, spin=None, procs=()) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        for name, p in procs:
            assert p.poll() is None, f"{name} ended early (status {p.returncode})"
        assert time.monotonic() < deadline, f"no {what} after {timeout:g} s"
        spin(0.05) if spin is not None else time.sleep(0.05)


@pytest.fixture(scope="module")
def crash_run(tmp_path_factory):
    from diagnostic_msgs.msg import DiagnosticArray

    from riser_msgs_py import diagnostics as dg

    tmp = tmp_path_factory.mktemp("crash")
    out, bag = tmp / "run", tmp / "bag"
    env = ros_env(225, tmp)
    hil = start([str(VENV_BIN / "riser-hil"), "--mode", "realtime", "--duration", "60", "--out", str(out),
                 "--no-figures", "--record", str(bag)], env, tmp / "hil.log")
    ckpt = out / "controller.checkpoint.json"
    reports: list[tuple[float, dict]] = []  # (receive wall time, read_status) of every /diagnostics status
    facts: dict = {}
    restarted = None
    try:
        with ros_node(225, tmp, "crash_test") as (node, spin):
            node.create_subscription(DiagnosticArray, dg.DIAGNOSTICS, lambda m: reports.extend(
                (time.monotonic(), dg.read_status(s)) for s in m.status), dg.QOS_DIAGNOSTICS)
            procs = [("riser-hil", hil)]
            wait_until(lambda: checkpoint_stamp(ckpt) >= KILL_AT * 1e9, 240, f"checkpoint at t >= {KILL_AT} s", spin, procs)
            pids = json.loads((out / "logs" / "pids.json").read_text())
            subprocess.run(["kill", "-KILL", str(pids["controller"])], check=True)  # only the one we mean
            killed_wall, facts["killed_epoch_ns"] = time.monotonic(), time.time_ns()
            wait_until(lambda: "controller exited" in (tmp / "hil.log").read_text(), 30, "restart hint", spin, procs)
            # the file is final once its writer is dead (a last write completed or never started)
            wait_until(lambda: not pid_alive(pids["controller"]), 30, "the killed controller gone", spin, procs)
            facts["checkpoint"] = json.loads(ckpt.read_text())
            wait_until(lambda: any(r["name"] == "backlash_actuator" and r["level"] == dg.ERROR
                                   for t, r in reports if t > killed_wall), 30, "actuator ERROR report", spin, procs)
            facts["watchdog_report_s"] = time.monotonic() - killed_wall
            restarted_wall = time.monotonic()
            restarted = start([str(VENV_BIN / "controller"), "--ros-args", "--params-file", str(out / "params.yaml"),
                               "-p", "hil.resume:=true"], env, tmp / "restarted.log")
            procs.append(("restarted controller", restarted))
            resumed_at = facts["checkpoint"]["stamp_ns"]
            wait_until(lambda: checkpoint_stamp(ckpt) > resumed_at, 240, "checkpoint from the restarted controller",
                       spin, procs)
            rejoined = checkpoint_stamp(ckpt)
            wait_until(lambda: checkpoint_stamp(ckpt) >= rejoined + AFTER * 1e9, 60, "a resumed run", spin, procs)
            wait_until(lambda: any(r["name"] == "backlash_actuator" and r["level"] == dg.OK
                                   and r["values"].get("watchdog") == "armed"
                                   for t, r in reports if t > killed_wall + facts["watchdog_report_s"]),
                       30, "actuator OK again", spin, procs)
            wait_until(lambda: any(r["name"] == "controller" and t > restarted_wall for t, r in reports), 30,
                       "report from the restarted controller", spin, procs)
            hil.send_signal(signal.SIGINT)  # the end of the run: riser-hil writes what it received
            facts["hil_status"] = hil.wait(timeout=120)
            facts["restarted_alive"] = restarted.poll() is None
    finally:
        stop(hil)
        if restarted is not None:
            facts["restarted_status"] = stop(restarted)
    facts.update(out=out, bag=bag, tmp=tmp, reports=reports, killed_wall=killed_wall, restarted_wall=restarted_wall)
    return facts


def bag_account(crash_run) -> str:
    """What the bag holds per topic (count, last log time after the SIGKILL or before it) and the end of the
    recorder's log: the evidence an assertion on the bag prints, so a bag that ends early says whether the
    recorder stopped taking messages or never got them."""
    bag = rosbag2.open_bag(crash_run["bag"])
    last: dict[str, tuple[int, int]] = {}
    for topic, log_ns, _ in bag.messages():
        n, _ = last.get(topic, (0, 0))
        last[topic] = (n + 1, log_ns)
    killed_ns = crash_run["killed_epoch_ns"]
    rows = [f"  {t}: {n} messages, the last {(ns - killed_ns) / 1e9:+.2f} s from the SIGKILL (wall)"
            for t, (n, ns) in sorted(last.items())]
    logs = crash_run["out"] / "logs" / "recorder.log"
    tail = logs.read_text(errors="replace").splitlines()[-8:] if logs.is_file() else ["(no recorder.log)"]
    return "\n".join(["bag:", *rows, "recorder.log:", *tail])


def test_diagnostics_from_every_node_about_once_a_second(crash_run):
    reports = crash_run["reports"]
    by_node: dict[str, list[float]] = {}
    for t, r in reports:
        by_node.setdefault(r["name"], []).append(t)
        assert r["level"] in (0, 1, 2) and r["hardware_id"], r
        for key in ("samples", "late_samples", "sample_rate_hz") if r["name"] == "plant" else ():
            float(r["values"][key])  # values parse as numbers
    assert set(NODES) <= set(by_node), sorted(by_node)
    killed, restarted = crash_run["killed_wall"], crash_run["restarted_wall"]
    assert any(t < killed for t in by_node["controller"])  # the first controller reported before its SIGKILL
    for name in NODES:
        # the controller: its second life (reports taken in after the restarted process was started: one the
        # first controller sent just before the SIGKILL can be taken in after it); the others: the whole run
        times = [t for t in by_node[name] if name != "controller" or t > restarted]
        span = times[-1] - times[0]
        assert len(times) >= (1 if name == "controller" else 3), (name, len(times))  # the second life is short
        # about 1 Hz (loosely: counts against the wall span seen, not a timing assert)
        assert 0.3 * span <= len(times) - 1 <= 3.0 * span + 2, (name, len(times), span)
    plant = [r for _, r in reports if r["name"] == "plant" and r["values"]["state"] == "running"]
    assert plant and all(float(r["values"]["expected_rate_hz"]) == 100.0 for r in plant[1:])


def test_watchdog_trip_is_an_error_and_the_plant_runs_on(crash_run):
    killed = crash_run["killed_wall"]
    reports = [(t, r) for t, r in crash_run["reports"] if t > killed]
    act = [r for _, r in reports if r["name"] == "backlash_actuator"]
    err = [r for r in act if r["level"] == 2]
    # trips before the SIGKILL are the machine's (a stall of the whole VM over the 0.5 s watchdog timeout, seen
    # under the suite's load, which can also fall between the last report and the kill); the kill adds one
    before = max((int(r["values"].get("watchdog_trips", 0)) for t, r in crash_run["reports"]
                  if t <= killed and r["name"] == "backlash_actuator"), default=0)
    assert err and "watchdog tripped" in err[0]["message"] and int(err[0]["values"]["watchdog_trips"]) >= before + 1
    first_err = act.index(err[0])
    assert any(r["level"] == 0 and r["values"]["watchdog"] == "armed" for r in act[first_err:])  # released again
    plant = [int(r["values"]["samples"]) for _, r in reports if r["name"] == "plant"]
    assert plant == sorted(plant) and plant[-1] - plant[0] >= 150  # 1.5 s and more at 100 Hz through the gap
    print(f"\nactuator ERROR on /diagnostics {crash_run['watchdog_report_s']:.2f} s (wall) after the SIGKILL")


def test_the_bag_shows_the_gap_zero_thrust_and_the_rejoined_controller(crash_run):
    bag = rosbag2.open_bag(crash_run["bag"])
    assert bag.complete, bag.problem  # riser-hil stopped its recorder with SIGINT: metadata.yaml written
    assert (crash_run["bag"] / "metadata.yaml").is_file()
    cmd = np.array([rosbag2.stamp_ns(m) for _, m in bag.decoded("/riser/command")], dtype=np.int64)
    cmd = np.unique(cmd)
    gaps = np.diff(cmd)
    k = int(np.argmax(gaps))
    resumed_at = crash_run["checkpoint"]["stamp_ns"]
    # more than the 0.5 s watchdog timeout without a command
    assert gaps[k] > 50 * 10_000_000, f"longest gap {gaps[k]} ns\n{bag_account(crash_run)}"
    # the file holds the last checkpoint its background writer finished (riser_core.control.checkpoint): one
    # output period behind the last command, or more while a write was in flight when the SIGKILL came (seen:
    # 60 ms behind on a quiet machine) or the writer thread waited its turn; never by the watchdog timeout
    assert resumed_at <= cmd[k] < resumed_at + 500_000_000, (resumed_at, cmd[k])
    assert cmd[-1] - cmd[k + 1] >= 1.0e9  # the restarted controller commanded on for a second and more
    plant = {rosbag2.stamp_ns(m): dict(zip(m.name, m.position)) for _, m in bag.decoded("/riser/plant/state")}
    stamps = np.array(sorted(plant))
    assert np.all(np.diff(stamps) == 50_000_000)  # the plant ran on through the gap: every output row
    # the thrust the plant applied in the gap: thrusts the actuator reported for commands before it (in realtime
    # a late sample holds the latest thrust received; on a loaded machine the loop runs up to ~0.5 s behind the
    # plant, so the rows after the last command still show the thrusts of the commands before it, arriving late),
    # then zero (the watchdog's, or the plant's own after hil.thrust_timeout without a report) until the new
    # commands, never anything else. The plant guarantees the zero by hil.thrust_timeout (1 s, wall) after the
    # last report received, which is no more than that timeout behind its stamp (older ones it ignores): 2.5 s
    answers = {m.wrench.force.x for _, m in bag.decoded("/riser/thrust") if rosbag2.stamp_ns(m) <= cmd[k]}
    gap_rows = [(s, plant[s]["tau"]) for s in stamps if cmd[k] < s < cmd[k + 1]]
    first_zero = next((i for i, (_, t) in enumerate(gap_rows) if t == 0.0), None)
    assert first_zero is not None, gap_rows[:5]
    held, zero = gap_rows[:first_zero], gap_rows[first_zero:]
    print(f"zero thrust applied {(zero[0][0] - cmd[k]) / 1e9:.3f} s after the last command, "
          f"{len(zero)} rows until the new commands; held before it: {sorted({t for _, t in held})}")
    # what to read when this fails: the thrusts reported around the last command, and the last commands
    def account() -> str:  # built only for a failure: it reads the bag again
        near = [(rosbag2.stamp_ns(m) - int(cmd[k]), m.wrench.force.x) for _, m in bag.decoded("/riser/thrust")
                if -50_000_000 <= rosbag2.stamp_ns(m) - cmd[k] <= 600_000_000]
        return (f"held {sorted({t for _, t in held})}, not answered by a thrust stamped <= the last command "
                f"{sorted({t for _, t in held} - answers)}; thrusts near the last command (ns after it, N): {near}; "
                f"the last commands' stamps: {cmd[max(0, k - 3):k + 1].tolist()}; rows after the first zero that "
                f"are not zero (ns after the last command, N): "
                f"{[(int(s - cmd[k]), t) for s, t in zero if t != 0.0][:10]}\n{bag_account(crash_run)}")
    assert all(t in answers for _, t in held) and all(t == 0.0 for _, t in zero), account()
    assert zero[0][0] - cmd[k] <= 2.5e9, (zero[0][0], cmd[k])
    zeros = [m.wrench.force.x for _, m in bag.decoded("/riser/thrust") if cmd[k] < rosbag2.stamp_ns(m) < cmd[k + 1]]
    assert zeros and all(z == 0.0 for z in zeros), account()


def test_the_restarted_controller_resumed_the_checkpointed_estimates(crash_run):
    ck = crash_run["checkpoint"]
    log = (crash_run["tmp"] / "restarted.log").read_text()
    assert f"(t = {ck['stamp_ns'] / 1e9:g} s)" in log and "resumed from" in log
    bag = rosbag2.open_bag(crash_run["bag"])
    rows = sorted((rosbag2.stamp_ns(m), dict(zip(m.name, m.position))) for _, m in bag.decoded("/riser/controller/state"))
    first_after = next((r for s, r in rows if s > ck["stamp_ns"] + 0.6e9), None)
    assert first_after is not None, f"no controller state 0.6 s after the checkpoint\n{bag_account(crash_run)}"
    from riser_core.control.controllers import Controller
    from riser_core.params import read_yaml

    fresh = Controller("adaptive_inverse_hil", read_yaml(crash_run["out"] / "params.yaml"), 0.01)
    from riser_core.tables.layouts import STATE

    moved = 0
    for name in ESTIMATES:
        learned, initial = ck["state"][name], float(fresh.state[STATE[name]])
        if abs(learned - initial) <= 0.05 * max(abs(learned), abs(initial)):
            continue  # not learned enough to tell a restored estimate from a restarted one (lambda_hat: 0.5 +- 1e-3)
        moved += 1  # the first row after the restart is near what was learned, far from the start value
        print(f"{name}: initial {initial:.6g}, checkpointed {learned:.6g}, first row after the restart "
              f"{first_after[name]:.6g}")
        assert abs(first_after[name] - learned) < 0.5 * abs(learned - initial), name
    assert moved >= 2


def test_riser_hil_health_line_and_summary(crash_run):
    out = crash_run["out"]
    assert crash_run["hil_status"] == 130  # ended by the test's SIGINT, results written
    log = (crash_run["tmp"] / "hil.log").read_text()
    assert "riser-hil: warning: controller exited (status -9)" in log and "-p hil.resume:=true" in log
    health = [line for line in log.splitlines() if line.startswith("health: ")]
    assert len(health) == 1 and all(f"{n} " in health[0] for n in NODES), log[-2000:]
    summary = json.loads((out / "summary.json").read_text())["diagnostics"]
    assert summary["health"] == health[0]
    assert summary["nodes"]["backlash_actuator"]["worst"] == "ERROR"
    assert summary["nodes"]["plant"]["values"]["mode"] == "realtime"


def test_bag_diagnostics_decode_with_rosbags(crash_run):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    names, levels = set(), set()
    with AnyReader([crash_run["bag"]], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        cons = [c for c in reader.connections if c.topic == "/diagnostics"]
        assert cons and cons[0].msgtype == "diagnostic_msgs/msg/DiagnosticArray"
        for con, _, raw in reader.messages(connections=cons):
            for st in reader.deserialize(raw, con.msgtype).status:
                names.add(st.name)
                levels.add((st.name, int(st.level)))
    assert set(NODES) <= names and ("backlash_actuator", 2) in levels, (levels, bag_account(crash_run))


def test_sigterm_closes_a_complete_bag(tmp_path):
    """The recorder records its own /diagnostics; SIGTERM (as systemd or docker stop sends) closes the bag."""
    from riser_plant.bringup.recording import start_recorder

    env = ros_env(226, tmp_path)
    rec = start_recorder(tmp_path / "bag", tmp_path, env, topics=["/diagnostics"])
    try:
        wait_until(lambda: _recorded(tmp_path / "bag") >= 1, 30, "a recorded report", procs=[("recorder", rec.proc)])
        rec.proc.send_signal(signal.SIGTERM)
        status = rec.proc.wait(timeout=30)
    finally:
        rec.stop()
    assert status == 0
    assert (tmp_path / "bag" / "metadata.yaml").is_file()
    bag = rosbag2.open_bag(tmp_path / "bag")
    assert bag.complete and bag.topics["/diagnostics"].count >= 1
    from riser_msgs_py.diagnostics import read_status

    assert {read_status(s)["name"] for _, m in bag.decoded("/diagnostics") for s in m.status} == {"recorder"}


def _recorded(bag: Path) -> int:
    """/diagnostics messages in the flushed chunks of a bag being written (0 if none yet)."""
    try:
        return rosbag2.open_bag(bag).topics["/diagnostics"].count
    except (rosbag2.BagError, KeyError, OSError):
        return 0

