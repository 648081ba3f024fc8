"""The Modbus TCP thruster with the real parts: riser-thruster-emulator's register map read back with a
pymodbus client, riser-hil --actuator modbus against backlash_actuator (realtime, 100 Hz, thruster.yaml),
and the drive killed (SIGKILL) and restarted in the middle of a run. The seam itself: tests/conformance."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hil_checks import skip_unless_the_machine_keeps_time
from host_cpu import cpu_times
from rosutil import pid_alive, start, stop, wait_for
from riser_core.runs.outputs import read_trace
from riser_core.params import merge, to_ros_yaml
from riser_plant.drivers.modbus import register_map as mm

HIL = [sys.executable, "-m", "riser_plant.bringup.hil"]
EMULATOR = [sys.executable, "-m", "riser_plant.drivers.modbus.emulator"]


def env_for(tmp: Path, domain: int) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR=str(tmp / "roslog"))
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


def emulator(tmp: Path, *args: str, port: int = 0, name: str = "emulator") -> tuple[subprocess.Popen, int]:
    from riser_plant.drivers.modbus.bringup import wait_listening

    log = tmp / f"{name}.log"
    proc = start(EMULATOR + ["--host", "127.0.0.1", "--port", str(port), *args], dict(os.environ), log)
    return proc, int(wait_listening(log, proc, 60).rpartition(":")[2])


COMPARISON_S = 15.0  # [s] simulated: the tip enters the 1 m band at ~11.5 s (headless), the shortest run with a time-to-band


COMPARISON_CPU: dict[str, tuple[int, int]] = {}  # cpu_times() when the comparison runs started


@pytest.fixture(scope="module", autouse=True)
def comparison_runs(request, tmp_path_factory):
    """riser-hil realtime with --actuator backlash and with --actuator modbus (thruster.yaml: adaptive_inverse_hil
    at 100 Hz, 2 MN, 1 MN/s), both started with the module's first test on their own domains; the other tests
    run meanwhile and the comparison test (last) waits for them (overlap: the test-time budget). Yields
    {name: (out, Popen)}, or nothing when the comparison test is not selected."""
    runs: dict = {}
    if not any(item.name.startswith("test_realtime_modbus_run_matches") for item in request.session.items):
        yield runs
        return
    tmp = tmp_path_factory.mktemp("comparison")
    COMPARISON_CPU["before"] = cpu_times()  # the host's share of the CPU while they run (skip_unless_...)
    for name, domain in (("backlash", 144), ("modbus", 145)):
        out = tmp / name
        runs[name] = (out, subprocess.Popen(HIL + ["--actuator", name, "--mode", "realtime", "--duration",
                                                   str(COMPARISON_S), "--no-figures", "--out", str(out)],
                                            env=env_for(tmp / name, domain), stdout=subprocess.PIPE,
                                            stderr=subprocess.PIPE, text=True, cwd=tmp))
    yield runs
    for _, proc in runs.values():
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=60)


@pytest.mark.parametrize("args,needle", [
    (["--port", "70000"], "--port must be in 0-65535"),
    (["--port", "0", "--set", "modbus.drive_tick=0"], "modbus.drive_tick must be in (0, 0.1], got 0.0; allowed: a number in (0, 0.1] [s]"),
    (["--port", "0", "--set", "modbus.drive_timeout=0.0005"], "modbus.drive_timeout must be > modbus.drive_tick"),
    (["--port", "0", "--set", "backlash.B=-1"], "backlash: varrho must be > 0 and B >= 0"),
    (["--port", "0", "--set", "modbus.unit_id=300"], "modbus.unit_id must be in [0, 247], got 300; allowed: an integer in [0, 247]"),
])
def test_the_emulator_refuses_bad_input_in_one_line(args, needle, capsys):
    from riser_plant.drivers.modbus.emulator import main

    assert main(args) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1, err


def test_a_busy_port_is_one_line_and_exit_2(tmp_path, capsys):
    from riser_plant.drivers.modbus.emulator import main

    proc, port = emulator(tmp_path)
    try:
        assert main(["--port", str(port)]) == 2
        err = capsys.readouterr().err
        assert f"cannot listen on 127.0.0.1:{port}" in err and len(err.strip().splitlines()) == 1, err
    finally:
        stop(proc)


def test_register_map_backlash_heartbeat_timeout_and_read_only_feedback(tmp_path):
    """The drive as a Modbus client sees it: the play (4) of paper.yaml (B = 3e6 N) in FEEDBACK, the
    acknowledged heartbeat, a stopped thruster once the heartbeat stops, and the read-only registers."""
    from pymodbus.client import ModbusTcpClient

    proc, port = emulator(tmp_path, "--set", "modbus.drive_timeout=0.2")
    client = ModbusTcpClient("127.0.0.1", port=port, timeout=5)
    assert client.connect()

    def feedback() -> list[int]:
        return client.read_holding_registers(mm.FEEDBACK, count=7, device_id=1).registers

    def exchange(gamma: float, hb: int, control: int = mm.CONTROL_ENABLE) -> list[int]:
        """Write a set-point, wait until a drive tick has taken it in (HEARTBEAT_ACK), read the feedback."""
        client.write_registers(mm.SETPOINT, [*mm.float_to_regs(gamma), hb, control], device_id=1)
        assert wait_for(lambda: feedback()[mm.HEARTBEAT_ACK - mm.FEEDBACK] == hb, 10)
        return feedback()

    try:
        regs = feedback()
        assert regs[mm.DRIVE_TIMEOUT_MS - mm.FEEDBACK] == 200 and regs[mm.TICK_US - mm.FEEDBACK] == 1000
        assert not regs[mm.STATUS - mm.FEEDBACK] & mm.STATUS_RUNNING  # no heartbeat yet: stopped
        got = []
        for hb, gamma in enumerate((2.0e6, 4.0e6, 5.0e6, 0.0, -4.5e6), start=1):
            regs = exchange(gamma, hb)
            got.append(mm.regs_to_float(regs[0:2]))
            assert regs[mm.STATUS - mm.FEEDBACK] & mm.STATUS_RUNNING
        assert got == [0.0, 1.0e6, 2.0e6, 2.0e6, -1.5e6]  # clamp(prev, gamma - B, gamma + B)
        # ENABLE clear: stopped, play reset
        regs = exchange(4.0e6, 6, control=0)
        assert mm.regs_to_float(regs[0:2]) == 0.0 and not regs[mm.STATUS - mm.FEEDBACK] & mm.STATUS_RUNNING
        assert mm.regs_to_float(exchange(4.0e6, 7)[0:2]) == 1.0e6
        # the heartbeat stops: the drive stops the thruster by itself and counts the timeout
        assert wait_for(lambda: bool(feedback()[mm.STATUS - mm.FEEDBACK] & mm.STATUS_HEARTBEAT_LOST), 30)
        regs = feedback()
        assert mm.regs_to_float(regs[0:2]) == 0.0 and regs[mm.TIMEOUTS - mm.FEEDBACK] == 1
        assert mm.regs_to_float(exchange(2.0e6, 8)[0:2]) == 0.0  # running again, from rest (1e6 would hold 1e6)
        # feedback is read-only; 4-9 do not exist
        assert client.write_registers(mm.FEEDBACK, [1, 2], device_id=1).isError()
        assert client.read_holding_registers(5, count=1, device_id=1).isError()
    finally:
        client.close()
        stop(proc)


@pytest.mark.parametrize("args,needle", [
    (["--actuator", "modbus", "--mode", "lockstep"], "--actuator modbus needs --mode realtime"),
    (["--actuator", "modbus", "--mode", "realtime", "--modbus-address", "localhost"], "--modbus-address: a Modbus"),
    (["--mode", "realtime", "--modbus-address", "127.0.0.1:1502"], "--modbus-address needs --actuator modbus"),
    (["--actuator", "modbus", "--mode", "realtime", "--composed"], "--actuator modbus needs the separate processes"),
])
def test_riser_hil_refuses_what_a_modbus_drive_cannot_do(tmp_path, args, needle, capsys):
    from riser_plant.bringup.hil import main

    assert main(args + ["--duration", "1", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "o").exists()


def _progress(path: Path) -> float:
    text = path.read_text() if path.exists() else ""
    return max([float(line.split()[1]) for line in text.splitlines() if line.strip().startswith("simulated ")],
               default=0.0)


def test_the_drive_killed_and_restarted_mid_run_the_driver_reconnects_and_the_run_goes_on(tmp_path, comparison_runs):
    """An open-ended realtime run (hil.duration only a bound): the drive SIGKILLed 2 s in, a new one started on
    the same port; once the driver is up again and the run has gone on 2 s of simulated time more, the test ends
    it with SIGINT (riser-hil writes what it received). Events, not a duration the new drive must beat."""
    bound = 300.0
    pfile = tmp_path / "drive.yaml"
    from helpers import params_with

    pfile.write_text(to_ros_yaml(merge(params_with(files=["thruster.yaml"]), {}, "test")))
    drive, port = emulator(tmp_path, "--params", str(pfile))
    out, progress = tmp_path / "run", tmp_path / "hil.stderr"
    with open(progress, "w") as fh:
        hil = subprocess.Popen(HIL + ["--actuator", "modbus", "--modbus-address", f"127.0.0.1:{port}", "--mode",
                                      "realtime", "--duration", str(bound), "--no-figures", "--out", str(out),
                                      "--set", "modbus.reconnect_timeout=60"],
                               env=env_for(tmp_path, 143), stdout=subprocess.PIPE, stderr=fh, text=True, cwd=tmp_path)
    driver_log = out / "logs" / "modbus_thruster.log"
    procs = [drive]
    try:
        assert wait_for(lambda: _progress(progress) >= 2.0 or hil.poll() is not None, 300), progress.read_text()
        drive.send_signal(signal.SIGKILL)  # the drive dies
        drive.wait(timeout=10)
        assert wait_for(lambda: "down" in driver_log.read_text() or hil.poll() is not None, 60), driver_log.read_text()
        assert hil.poll() is None, "the run did not go on without its drive"
        # a new drive on the same port: its start-up (seconds) is the time the driver has none
        drive, _ = emulator(tmp_path, "--params", str(pfile), port=port, name="emulator2")
        procs.append(drive)
        assert wait_for(lambda: "up again (reconnect " in driver_log.read_text() or hil.poll() is not None, 120), \
            driver_log.read_text()
        assert hil.poll() is None, "the run ended before the driver reconnected: " + progress.read_text()[-2000:]
        resumed = _progress(progress)
        assert wait_for(lambda: _progress(progress) >= resumed + 2.0 or hil.poll() is not None, 120), \
            progress.read_text()[-2000:]
        hil.send_signal(signal.SIGINT)  # the end of the run
        stdout, _ = hil.communicate(timeout=300)
    finally:
        if hil.poll() is None:
            hil.send_signal(signal.SIGINT)
            hil.wait(timeout=60)
        stop(*procs)
    assert hil.returncode == 130, progress.read_text()[-2000:] + stdout  # ended by the SIGINT, results written
    log = driver_log.read_text()
    assert "down" in log and "up again (reconnect " in log, log
    trace = read_trace(out / "trace.csv")
    t, tau = trace["t"], trace["tau"]
    assert t[0] == 0.0 and t[-1] >= resumed + 1.0 and np.allclose(np.diff(t), 0.05)  # every row: the run went on
    zero = tau == 0.0
    # the longest run of exactly zero thrust: while the drive was dead (>= 0.5 s), after it was killed
    best, run, end = 0, 0, 0
    for i, z in enumerate(zero):
        run = run + 1 if z else 0
        if run > best:
            best, end = run, i
    assert best * 0.05 >= 0.5 and t[end - best + 1] >= 1.5, (best, t[end])
    assert np.count_nonzero(tau[end + 1:]) > 0.5 * len(tau[end + 1:]) > 0  # thrust again from the new drive
    assert not pid_alive(drive.pid)


def test_no_drive_fails_configure_and_a_frozen_drive_never_blocks_the_executor(tmp_path):
    """modbus_thruster with no drive at its address: configure fails (one log line), the node stays up,
    unconfigured. Then a drive appears, configure and activate through the services, and the drive is frozen
    (SIGSTOP): with modbus.io_timeout = 60 s a driver doing I/O in its executor would answer nothing for a
    minute; this one answers every command within its budget (from the last feedback) while the drive is
    frozen, and the drive's own answers again once it runs (SIGCONT)."""
    import socket

    from lifecycle_msgs.msg import Transition
    from seam_harness import Implementation, Probe, close_all, seam_env, suite_params

    with socket.socket() as s:  # a free port, closed again: nothing listens there
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    pfile = tmp_path / "params.yaml"
    pfile.write_text(to_ros_yaml(suite_params(**{"modbus.address": f"127.0.0.1:{port}", "hil.autostart": True,
                                                 "modbus.io_timeout": 60.0, "modbus.io_budget": 0.05,
                                                 "modbus.connect_timeout": 1.0})))
    env = seam_env(tmp_path, 146)
    impl = Implementation("modbus_thruster", "modbus_thruster")
    log = tmp_path / "driver.log"
    impl.procs.append(start([sys.executable, "-m", "riser_plant.drivers.modbus.thruster", "--ros-args", "--params-file",
                             str(pfile)], env, log))
    probe = None
    saved = {k: os.environ.get(k) for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOG_DIR")}
    os.environ.update({k: env[k] for k in saved})
    try:
        assert wait_for(lambda: "configure failed: no Modbus TCP drive answers" in log.read_text(), 120), log.read_text()
        probe = Probe(impl, 146)
        assert probe.state() == "unconfigured" and impl.procs[0].poll() is None
        drive, _ = emulator(tmp_path, "--params", str(pfile), port=port)
        impl.procs.append(drive)
        assert probe.transition(Transition.TRANSITION_CONFIGURE) and probe.transition(Transition.TRANSITION_ACTIVATE)
        assert probe.wait(probe.connected, 60)
        # the play from 0 to 4e6 - B; an exchange over the 50 ms budget (a loaded host) is answered with the last
        # feedback, the drive's 0 before it: re-sent until answered (4e6 again leaves the play where it is)
        assert probe.wait(lambda: probe.command(4.0e6)[1] == 1.0e6, 60)
        drive.send_signal(signal.SIGSTOP)
        try:
            answers = [probe.command(g, timeout=30) for g in (5.0e6, 6.0e6, 7.0e6)]  # 30 s < io_timeout 60 s
        finally:
            drive.send_signal(signal.SIGCONT)
        assert [tau for _, tau in answers] == [1.0e6] * 3  # the last feedback: the frozen drive answers nothing
        assert probe.wait(lambda: probe.command(8.0e6)[1] == 5.0e6, 60)  # the drive again: play from 1e6 to 8e6 - B
        assert probe.wait(lambda: any(int(d["values"].get("io_overruns", 0)) >= 3 for d in probe.diag), 30)
    finally:
        close_all(probe, impl)
        for k, v in saved.items():
            os.environ.pop(k, None) if v is None else os.environ.__setitem__(k, v)


@pytest.mark.timing
def test_realtime_modbus_run_matches_the_backlash_actuator_run_within_20_percent(comparison_runs):
    """Time-to-band and RMS of the tip offset (over the whole run: rms_window 20 s > 15 s, the transient) of the
    modbus_thruster + emulator run within 20 % of the backlash_actuator run with the same thruster model."""
    results = {}
    for name, (out, proc) in comparison_runs.items():
        stdout, stderr = proc.communicate(timeout=600)
        assert proc.returncode == 0, stderr[-2000:]
        results[name] = json.loads((out / "summary.json").read_text())
    b, m = results["backlash"], results["modbus"]
    assert m["hil"]["actuator"] == "modbus" and b["hil"]["actuator"] == "backlash"
    for name, summary in results.items():
        skip_unless_the_machine_keeps_time(summary, 0.01, f"control quality of the realtime {name} run",
                                           COMPARISON_CPU["before"])
    for key in ("rms_p_tip", "settle_time"):
        assert b["metrics"][key] is not None and m["metrics"][key] is not None, (key, b["metrics"], m["metrics"])
        assert abs(m["metrics"][key] - b["metrics"][key]) <= 0.2 * abs(b["metrics"][key]), (key, b["metrics"][key],
                                                                                            m["metrics"][key])
    assert m["metrics"]["max_abs_tau"] > 1.0e6  # the drive delivered thrust: not a run with the thruster off
