"""Helpers for tests that run ROS 2 nodes as real processes.

Every test gets its own ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a ROS_LOG_DIR in its
temporary folder; processes are ended by PID (SIGINT, then SIGKILL after a grace period).
"""
from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from collections.abc import Callable

from riser_plant.bringup.child_process import dies_with_parent

REPO = Path(__file__).resolve().parents[2]
# Domains 20..139 are this allocator's (the test files with domains of their own use 140 and above). Each
# pytest-xdist worker takes its own slice of them, so two tests running at once never share a domain.
_FIRST, _COUNT = 20, 120


def _slice() -> tuple[int, int]:
    """(first domain, how many) of this test process: the whole range, or worker w's share of it."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    if not worker.startswith("gw") or workers <= 1:
        return _FIRST, _COUNT
    size = _COUNT // workers
    return _FIRST + int(worker[2:]) % workers * size, size


_domains = itertools.count()


def new_domain() -> int:
    """A ROS domain no other test running at the same time uses (cycled within this process's slice)."""
    first, size = _slice()
    return first + next(_domains) % size


def ros_env(tmp: Path) -> dict:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(new_domain())
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_LOG_DIR"] = str(tmp / "roslog")
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


def child_setup() -> None:
    """Popen preexec_fn of every process a test starts: it dies with the pytest process that started it (a worker
    killed by a timeout takes its nodes), and starts with SIGINT at its default, as a command typed at a
    terminal does (a suite run in the background, `make test &`, would hand down an ignored SIGINT)."""
    _dies_with_pytest()
    signal.signal(signal.SIGINT, signal.SIG_DFL)


_dies_with_pytest = dies_with_parent()


def start(cmd: list[str], env: dict, log: Path) -> subprocess.Popen:
    fh = open(log, "w")
    proc = subprocess.Popen(cmd, env=env, stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            preexec_fn=child_setup)
    fh.close()
    return proc


def node_cmd(module: str, params: Path | None = None, *ros_args: str) -> list[str]:
    cmd = [sys.executable, "-m", module, "--ros-args"]
    if params is not None:
        cmd += ["--params-file", str(params)]
    return cmd + list(ros_args)


def stop(*procs: subprocess.Popen, grace: float = 10.0) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    deadline = time.monotonic() + grace
    for p in procs:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=10)


def wait_for(predicate: Callable[[], bool], timeout: float, spin: Callable[[], None] | None = None) -> bool:
    """Poll (spinning `spin` if given) until predicate() or timeout; returns the predicate's last value."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if spin is not None:
            spin()
        else:
            time.sleep(0.05)
        if predicate():
            return True
    return predicate()


# what a log must never hold: a Python traceback, an exception rclpy caught in a callback, an interpreter abort
PROBLEM_MARKERS = ("Traceback (most recent call last)", "Exception in ", "Fatal Python error")
LOG_SUFFIXES = {".log", ".txt", ".out", ".err"}


def log_files(*roots: Path) -> list[Path]:
    """The log files under these files or folders: *.log and the like, and every file of a `roslog` or `logs`
    folder (where rcl and riser-hil write the nodes' logs)."""
    found = []
    for root in roots:
        root = Path(root)
        candidates = [root] if root.is_file() else (p for p in root.rglob("*") if p.is_file())
        for path in candidates:
            if path.suffix in LOG_SUFFIXES or {"roslog", "logs"} & set(path.parts[-3:-1]):
                found.append(path)
    return sorted(found)


def log_problems(*roots: Path) -> list[str]:
    """`file:line: text` of every log line under `roots` that shows a traceback or a callback exception."""
    problems = []
    for path in log_files(*roots):
        try:
            text = path.read_text(errors="replace")
        except OSError:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            if any(marker in line for marker in PROBLEM_MARKERS):
                problems.append(f"{path}:{n}: {line.strip()[:300]}")
    return problems


def assert_clean_logs(*roots: Path) -> None:
    """Fail naming every traceback or callback exception in the logs under `roots` (a node that died noisily,
    or a race at shutdown, fails the test that saw it even when the test's own assertions passed)."""
    problems = log_problems(*roots)
    assert not problems, "a log shows a Python traceback or a callback exception:\n  " + "\n  ".join(problems[:20])


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is not alive
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def wardens_of(tmp: Path) -> list[int]:
    """PIDs of the riser-warden processes (riser_plant/bringup/warden.py) of launchers this test started: those
    whose environment names the test's temporary folder (its ROS_LOG_DIR)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if (entry / "comm").read_text().strip() != "riser-warden":
                continue
            if str(tmp).encode() in (entry / "environ").read_bytes() and pid_alive(int(entry.name)):
                found.append(int(entry.name))
        except (FileNotFoundError, ProcessLookupError, PermissionError):
            continue
    return found
