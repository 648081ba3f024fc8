"""Real-time tuning of the HIL graph on a Linux host: SCHED_FIFO for the node processes and a CPU wake-up
latency request. Both are what a real-time Linux test rig does (cyclictest -p/-m style); both are opt-in
(`riser-hil --rt-priority N --cpu-latency-qos`) because they change how the machine schedules and idles.

* SCHED_FIFO priority N (1-99) for plant, actuator and controller: a node that wakes for a message runs at
  once instead of queueing behind ordinary processes (the launcher's monitor, a recorder, a build). Needs
  CAP_SYS_NICE (root) or an rtprio limit (`ulimit -r`, /etc/security/limits.conf).
* /dev/cpu_dma_latency = 0 (Linux PM QoS) while the run lasts: idle CPUs poll instead of entering a sleep
  state, so a wake-up costs microseconds instead of tens to hundreds (a virtual machine's halt is a VM exit).
  Idle cores then show as busy; the request ends when the file is closed (at the end of the run).
"""
from __future__ import annotations

import os
import struct
import subprocess
import sys
from typing import Optional
from collections.abc import Callable

from riser_core.errors import RiserError

CPU_LATENCY_FILE = "/dev/cpu_dma_latency"


def fifo_limits() -> tuple[int, int]:
    return os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)


def check_fifo(priority: int) -> None:
    """Raise RiserError unless a child process may run with SCHED_FIFO at `priority` (tried in a child)."""
    lo, hi = fifo_limits()
    if not lo <= priority <= hi:
        raise RiserError(f"--rt-priority {priority}: a SCHED_FIFO priority must be in {lo}..{hi}")
    probe = (f"import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param({priority}))")
    res = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    if res.returncode != 0:
        reason = res.stderr.strip().splitlines()[-1] if res.stderr.strip() else f"exit {res.returncode}"
        raise RiserError(f"--rt-priority {priority}: SCHED_FIFO is not permitted here ({reason}); it needs "
                         "CAP_SYS_NICE (root) or an rtprio limit (ulimit -r); run without --rt-priority")


def fifo_permitted(priority: int) -> bool:
    """Whether check_fifo(priority) passes (for benchmarks and tests that use tuning where they can)."""
    try:
        check_fifo(priority)
    except RiserError:
        return False
    return True


def fifo_preexec(priority: Optional[int]) -> Optional[Callable[[], None]]:
    """A Popen preexec_fn that puts the child (and every thread it starts, DDS's included) on SCHED_FIFO."""
    if not priority:
        return None

    def apply() -> None:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))

    return apply


POLICY_NAMES = {os.SCHED_OTHER: "SCHED_OTHER", os.SCHED_FIFO: "SCHED_FIFO", os.SCHED_RR: "SCHED_RR",
                os.SCHED_BATCH: "SCHED_BATCH", os.SCHED_IDLE: "SCHED_IDLE"}


def scheduling_of(pid: int) -> tuple[str, int]:
    """(policy name, priority) of a process (or of one thread: a thread id), for the run's summary and for tests."""
    policy = os.sched_getscheduler(pid)
    return POLICY_NAMES.get(policy, str(policy)), os.sched_getparam(pid).sched_priority


def idle_scheduling() -> int:
    """Put every thread of this process on SCHED_IDLE (the lowest class: it runs only on CPU time no ordinary or
    real-time thread wants; no privilege needed); threads started later inherit it from the one that starts them.
    For a process that watches the rig and must never take CPU from its control loop (riser-live). Returns the
    number of threads it found (a thread that ended meanwhile included)."""
    tids = [int(t) for t in os.listdir("/proc/self/task")]
    for tid in tids:
        try:
            os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))
        except ProcessLookupError:  # a thread that ended in between
            pass
    return len(tids)


class CpuLatencyRequest:
    """Hold a PM QoS CPU latency request of `microseconds` (0: no idle sleep states) while open."""

    def __init__(self, microseconds: int = 0, path: str = CPU_LATENCY_FILE) -> None:
        self.microseconds, self.path = int(microseconds), path
        self.fd: Optional[int] = None

    def __enter__(self) -> CpuLatencyRequest:
        try:
            self.fd = os.open(self.path, os.O_WRONLY)
            os.write(self.fd, struct.pack("i", self.microseconds))
        except OSError as exc:
            if self.fd is not None:
                os.close(self.fd)
                self.fd = None
            raise RiserError(f"--cpu-latency-qos: cannot write {self.path} ({exc.strerror}); it needs write "
                             "access to that file (root on most systems); run without --cpu-latency-qos") from exc
        return self

    def __exit__(self, *exc) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None
