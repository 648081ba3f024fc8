"""Real-time tuning of the graph (riser_plant.bringup.rt_tuning, riser-hil --rt-priority / --cpu-latency-qos) and the
cheap bookkeeping of the control loop (latency log, reused messages)."""
from __future__ import annotations

import json
import os
import struct
import subprocess
import sys

import numpy as np
import pytest

from rosutil import ros_env
from riser_core.errors import RiserError
from riser_plant.bringup.rt_tuning import CPU_LATENCY_FILE, fifo_permitted

try:  # rclpy is pinned in requirements.lock: an install without it is broken, never a reason to skip
    import rclpy  # noqa: F401  (riser-hil and the nodes these tests start need it)
except ImportError as exc:
    raise ImportError(f"rclpy (ros-rclpy, pinned in requirements.lock) cannot be imported: {exc}; "
                      "the environment is broken: rebuild it with `make venv`") from exc

HIL = [sys.executable, "-m", "riser_plant.bringup.hil"]


def test_latency_log_matches_numpy_on_the_same_values():
    from riser_plant.plant_node import LatencyLog

    rng = np.random.default_rng(3)
    values = rng.gamma(4.0, 1e-4, size=10_000)  # more than the initial capacity: the array must grow
    log = LatencyLog()
    assert np.isnan(log.max) and np.isnan(log.mean) and all(np.isnan(log.percentiles(50, 99)))
    for v in values:
        log.add(float(v))
    assert log.n == values.size
    assert log.max == values.max()
    assert log.mean == pytest.approx(values.mean(), rel=1e-12)
    assert log.percentiles(50, 99) == pytest.approx(tuple(np.percentile(values, [50, 99])), rel=0, abs=0)


def test_refilled_messages_equal_freshly_built_ones():
    from riser_msgs_py import convert as cv

    s = np.linspace(0.0, 1000.0, 21)
    msg = cv.profile_msg(s, np.zeros(21), 1000.0, 0)
    p = np.sin(s / 300.0)
    cv.fill_profile(msg, p.tolist(), 1_234_000_000)
    fresh = cv.profile_msg(s, p, 1000.0, 1_234_000_000)
    assert cv.read_profile(msg) == cv.read_profile(fresh)
    assert [cv.stamp_ns(ps.header.stamp) for ps in msg.poses] == [1_234_000_000] * 21
    assert msg == fresh
    w = cv.wrench_msg(0.0, 0)
    assert cv.set_wrench(w, -2.5e5, 7_000_000_123) == cv.wrench_msg(-2.5e5, 7_000_000_123)
    assert cv.read_wrench(w) == (7_000_000_123, -2.5e5)


@pytest.mark.parametrize("priority", ["0", "100", "-3"])
def test_bad_rt_priority_is_one_clear_line(tmp_path, priority):
    env = ros_env(tmp_path)
    res = subprocess.run(HIL + ["--mode", "realtime", "--duration", "1", "--control-period", "0.01",
                                "--controller", "he2011", "--rt-priority", priority, "--out", str(tmp_path / "o")],
                         env=env, capture_output=True, text=True, timeout=120)
    if priority == "0":  # 0 means off: not an error; the run goes ahead untuned
        assert res.returncode == 0, res.stderr
        hil = json.loads((tmp_path / "o" / "summary.json").read_text())["hil"]
        assert set(hil["scheduling"].values()) == {"SCHED_OTHER 0"}
        assert hil["cpu_latency_qos"] is False
        return
    assert res.returncode == 2
    assert res.stderr.strip().count("\n") == 0
    assert "--rt-priority" in res.stderr and "1..99" in res.stderr
    assert not (tmp_path / "o" / "logs" / "pids.json").exists()  # refused before any node was started


def test_cpu_latency_request_writes_its_value_to_a_stand_in_file_and_closes_it(tmp_path):
    from riser_plant.bringup.rt_tuning import CpuLatencyRequest

    fake = tmp_path / "cpu_dma_latency"  # a regular file: what is written, not what the kernel does with it
    fake.write_bytes(b"")
    with CpuLatencyRequest(0, path=str(fake)) as req:
        assert req.fd is not None
        assert struct.unpack("i", fake.read_bytes()) == (0,)
    assert req.fd is None
    with pytest.raises(RiserError, match="--cpu-latency-qos: cannot write .*run without --cpu-latency-qos"):
        with CpuLatencyRequest(0, path=str(tmp_path / "missing" / "file")):
            pass


def _cpu_latency_target() -> int:
    """The kernel's current PM QoS CPU latency target [us] (the minimum of all open requests)."""
    with open(CPU_LATENCY_FILE, "rb") as fh:
        return struct.unpack("i", fh.read(4))[0]


@pytest.mark.skipif(not os.access(CPU_LATENCY_FILE, os.W_OK),
                    reason=f"this machine cannot do it: {CPU_LATENCY_FILE} is missing or not writable here (root "
                    "on most systems); the stand-in file test covers what CpuLatencyRequest writes")
def test_cpu_latency_request_holds_the_kernel_target_while_open():
    from riser_plant.bringup.rt_tuning import CpuLatencyRequest

    ours = 7  # us: an unusual value, so the target read back is ours and not another process's request
    before = _cpu_latency_target()
    if before <= ours:
        pytest.skip(f"another process holds a CPU latency request of {before} us <= {ours} us: ours cannot be seen")
    with CpuLatencyRequest(ours):
        assert _cpu_latency_target() == ours  # the kernel applies it while the file is open
    assert _cpu_latency_target() != ours  # and drops it when the file is closed


@pytest.mark.skipif(not fifo_permitted(10), reason="this machine cannot do it: SCHED_FIFO priority 10 is not "
                    "permitted here (needs CAP_SYS_NICE or an rtprio limit, ulimit -r)")
def test_rt_priority_puts_the_three_nodes_on_sched_fifo(tmp_path):
    env = ros_env(tmp_path)
    args = ["--mode", "realtime", "--rtf", "1", "--controller", "adaptive_inverse_sd", "--control-period", "0.001",
            "--duration", "2", "--no-figures", "--rt-priority", "10", "--out", str(tmp_path / "o")]
    if os.access(CPU_LATENCY_FILE, os.W_OK):
        args.append("--cpu-latency-qos")
    res = subprocess.run(HIL + args, env=env, capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stderr
    hil = json.loads((tmp_path / "o" / "summary.json").read_text())["hil"]
    assert hil["scheduling"] == {"plant": "SCHED_FIFO 10", "backlash_actuator": "SCHED_FIFO 10",
                                 "controller": "SCHED_FIFO 10"}
    assert hil["cpu_latency_qos"] is ("--cpu-latency-qos" in args)
    assert hil["plant"]["samples"] == 2000
    # the launcher itself (and so its monitor) stays an ordinary process
    assert os.sched_getscheduler(0) == os.SCHED_OTHER
    assert hil["plant"]["late_samples"] < hil["plant"]["samples"]  # the loop ran: not every sample late


IDLE_PROBE = """
import json, os, threading
from riser_plant.bringup.rt_tuning import idle_scheduling, scheduling_of
hold = threading.Event()
before = threading.Thread(target=hold.wait)  # a thread that exists before (like the DDS threads of a node)
before.start()
changed = idle_scheduling()
after = threading.Thread(target=hold.wait)  # one started afterwards (like the WebSocket server's)
after.start()
print(json.dumps({"changed": changed, "policies": {t: scheduling_of(int(t))[0] for t in os.listdir("/proc/self/task")}}))
hold.set()
"""


def test_idle_scheduling_puts_every_thread_of_the_process_on_sched_idle_and_new_threads_inherit_it():
    """riser-live's CPU class (live_node: `scheduling` idle by default): every thread, the ones that already ran
    and the ones started after, runs SCHED_IDLE, in a process of its own (the test's own stays as it is)."""
    res = subprocess.run([sys.executable, "-c", IDLE_PROBE], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["changed"] == 2  # the main thread and the one started before
    assert len(out["policies"]) == 3 and set(out["policies"].values()) == {"SCHED_IDLE"}, out["policies"]
    assert os.sched_getscheduler(0) == os.SCHED_OTHER
