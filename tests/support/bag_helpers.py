"""Helpers of the bag tests: a ROS environment per test, processes stopped by PID, a test-side node."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

from rosutil import child_setup

VENV_BIN = Path(sys.executable).parent


def ros_env(domain: int, tmp: Path) -> dict:
    """The environment of every process a test starts: its own domain, localhost discovery, a temporary log dir."""
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_LOG_DIR=str(tmp / "roslog"))
    return env


def start(cmd: list[str], env: dict, log: Path) -> subprocess.Popen:
    with open(log, "w") as fh:
        return subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
                                preexec_fn=child_setup)


def stop(proc: subprocess.Popen, grace: float = 10.0) -> int:
    """SIGINT, then SIGKILL after `grace` s; only this process."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait(timeout=5)


def wait_for_text(path: Path, text: str, proc: subprocess.Popen, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and text in path.read_text(errors="replace"):
            return
        assert proc.poll() is None, f"process ended early: {path.read_text(errors='replace')}"
        time.sleep(0.05)
    raise AssertionError(f"'{text}' not in {path} after {timeout} s")


@contextmanager
def ros_node(domain: int, tmp: Path, name: str = "bag_test"):
    """rclpy in this process on `domain`: yields (node, spin(seconds, until=None))."""
    import rclpy
    from rclpy.node import Node

    from riser_msgs_py.node_utils import make_executor

    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_LOG_DIR"] = str(tmp / "roslog")
    rclpy.init(domain_id=domain)
    node = Node(name)
    executor = make_executor()
    executor.add_node(node)

    def spin(seconds: float, until=None) -> bool:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            if until is not None and until():
                return True
            executor.spin_once(timeout_sec=0.02)
        return until is not None and until()

    try:
        yield node, spin
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown()


def distinct(items, where: str) -> list:
    """(key, value) pairs in order of first appearance, each key once. A reliable reader may be handed a sample
    twice, and a re-sent sample is recorded and answered twice: a key seen again must carry the same value
    (AssertionError naming `where` and both values otherwise)."""
    first: dict = {}
    for key, value in items:
        first.setdefault(key, value)
        assert value == first[key], f"{where}: {key} with two different values, {first[key]!r} and {value!r}"
    return list(first.items())
