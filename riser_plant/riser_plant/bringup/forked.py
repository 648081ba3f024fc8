"""Node processes forked from a warmed launcher: the imports and the numba kernels loaded once per run, not once
per node.

A node started as `python -m <module>` spends about 1.0 s of CPU before its first sample: ~0.65 s importing
(rclpy, numpy, numba, the core) and ~0.4 s loading its kernels (numba's type registry, each dispatcher from
the on-disk cache). riser-hil starts three of them per run, on machines that may have two
cores. A child forked from a launcher that has done this work once (`warm`) starts its node in a fraction of
that: the same module's `main` with the same command line, in a process of its own (its own PID, log file,
signals, exit status, and the node name as its process name: `ps -o comm`, top).

Forking is only safe before the launcher has a ROS context or Python threads of its own: `fork_node` returns
None then, and the caller starts the node with exec. The launcher does have native threads by then: LTTng-UST's
two listener threads (the tracing library the ROS wheels bundle, loaded with rclpy) and the BLAS thread pools.
OpenBLAS stops its pool before a fork and starts it again in the child (pthread_atfork); LTTng-UST asks a program that forks
without exec to call its fork hooks around the fork (what its liblttng-ust-fork.so does when preloaded), and
`fork` does. A forked child waits on a pipe until `release()`: the launcher brings up its own DDS participant
first (discovery is quicker when a newcomer finds the others already there). A forked node that does not end
after its launcher died is killed by the run's warden (bringup/warden.py) after a grace period.
Forking is opt-in, RISER_HIL_FORK=1 in the environment: in one of two suite runs with one core busy a forked
plant ended its run with a segmentation fault (cause not found; the exec'd nodes have never shown one), and
once in seven suite runs a forked controller outlived its SIGKILLed launcher (before the warden and the LTTng
hooks); by default riser-hil execs its nodes.
"""
from __future__ import annotations

import ctypes
import functools
import gc
import importlib
import os
import subprocess
import sys
import threading
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

PR_SET_NAME = 15  # <linux/prctl.h>: the process name (comm, 15 bytes) that ps -o comm and top show
_libc = ctypes.CDLL(None, use_errno=True)
_held: set[int] = set()  # write ends of the pipes of children not yet released (closed in every later child)


def enabled() -> bool:
    """Forking is on with RISER_HIL_FORK=1 (off by default)."""
    return os.environ.get("RISER_HIL_FORK", "0") == "1"


SIGSET_BYTES = 128  # sizeof(sigset_t) in glibc (1024 bits), the hooks' saved signal mask


@functools.lru_cache(maxsize=1)
def _lttng_ust() -> ctypes.CDLL | None:
    """The LTTng-UST library this process has loaded (with rclpy: ros2_tracing's tracepoints), or None; looked
    for once (a fork before rclpy is imported finds none, and the launcher forks after its imports)."""
    with open("/proc/self/maps") as maps:
        paths = {parts[5].strip() for parts in (line.split(maxsplit=5) for line in maps) if len(parts) == 6}
    for path in sorted(paths):
        name = os.path.basename(path)
        if name.startswith("liblttng-ust-") and not name.startswith("liblttng-ust-tracepoint") and ".so" in name:
            try:
                lib = ctypes.CDLL(path, mode=os.RTLD_NOLOAD)
            except OSError:
                continue
            if all(hasattr(lib, f) for f in ("ust_before_fork", "ust_after_fork_parent", "ust_after_fork_child")):
                return lib
    return None


def fork() -> int:
    """os.fork with LTTng-UST's fork hooks around it where the library is loaded: its locks held across the fork,
    its state and listener threads made anew in the child (liblttng-ust-fork.so's fork, called explicitly)."""
    ust = _lttng_ust()
    if ust is None:
        return os.fork()
    mask = ctypes.create_string_buffer(SIGSET_BYTES)
    ust.ust_before_fork(mask)
    try:
        pid = os.fork()
    except BaseException:
        ust.ust_after_fork_parent(mask)
        raise
    if pid == 0:
        ust.ust_after_fork_child(mask)
    else:
        ust.ust_after_fork_parent(mask)
    return pid


def warm(modules: Sequence[str], params: Mapping | None) -> None:
    """Import the node modules and load the kernels the run's core objects use (as each node's warm_up does),
    in this process, so that every child forked after it has them. The kernels are an optimisation only: a
    configuration the core refuses is left for the node to report (its error message, its exit status)."""
    for module in modules:
        importlib.import_module(module)
    if params is None:
        return
    from riser_core.errors import RiserError
    from riser_core.runs.simulation import Scenario

    try:
        sc = Scenario(dict(params), 1.0)
    except RiserError:
        return
    for obj in (sc.plant, sc.controller, sc.faults, sc.sensors):  # the actuator has no kernel (jitable)
        obj.warm_up()


class ForkedChild:
    """A forked node process, with the part of subprocess.Popen's interface a launcher uses: pid, returncode,
    poll, wait, send_signal, kill; and release (let it start its node)."""

    def __init__(self, pid: int, go_fd: int) -> None:
        self.pid = pid
        self.returncode: int | None = None
        self._go: int | None = go_fd

    def release(self) -> None:
        """Let the child go on to rclpy.init and its node (once; closing the pipe without this ends it)."""
        if self._go is not None:
            try:
                os.write(self._go, b"g")
            except OSError:  # the child is gone already: its exit status says why
                pass
            self.abandon()  # the pipe's work is done: closed, as for a child never released

    @property
    def released(self) -> bool:
        return self._go is None

    def abandon(self) -> None:
        """End a child that was never released: its pipe closed unwritten, it exits (status 0) without a node."""
        if self._go is not None:
            os.close(self._go)
            _held.discard(self._go)
            self._go = None

    def poll(self) -> int | None:
        if self.returncode is None:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid == self.pid:
                self.returncode = os.waitstatus_to_exitcode(status)  # -N: ended by signal N, as Popen
                self.abandon()
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        deadline = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if deadline is not None and time.monotonic() > deadline:
                raise subprocess.TimeoutExpired(f"forked node {self.pid}", timeout or 0.0)
            time.sleep(0.01)
        assert self.returncode is not None
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:  # not reaped: the PID is still this child's (a zombie at worst)
            os.kill(self.pid, sig)

    def kill(self) -> None:
        import signal

        self.send_signal(signal.SIGKILL)


def fork_node(name: str, module: str, argv: Sequence[str], env: Mapping[str, str], log: Path,
              preexec: Callable[[], None] | None = None) -> ForkedChild | None:
    """Fork a child that runs `module`'s main(argv) with `env` as its environment, stdout and stderr to `log`,
    `preexec` (PR_SET_PDEATHSIG, scheduling) applied, once released; None where forking is not safe (a thread
    besides the main one) or turned off."""
    if not enabled() or threading.active_count() > 1:
        return None
    sys.stdout.flush()
    sys.stderr.flush()
    go_r, go_w = os.pipe()
    gc.collect()
    gc.freeze()  # what was imported stays shared with the children (no copy on a collector's write)
    pid = fork()
    if pid:
        gc.unfreeze()
        os.close(go_r)
        _held.add(go_w)
        return ForkedChild(pid, go_w)
    for held in (go_w, *_held):  # another child's pipe open here would keep it from seeing the launcher end
        os.close(held)
    _child(name, module, list(argv), dict(env), log, go_r, preexec)  # never returns
    raise AssertionError("unreachable")


def _child(name: str, module: str, argv: list[str], env: dict[str, str], log: Path, go_r: int,
           preexec: Callable[[], None] | None) -> None:
    code = 1
    try:
        fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        os.close(fd)
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.close(null)
        for stream in (sys.stdout, sys.stderr):  # a line in the log as soon as it is printed, even before a SIGKILL
            stream.reconfigure(line_buffering=True)  # type: ignore[union-attr]
        _libc.prctl(PR_SET_NAME, ctypes.c_char_p(name.encode()[:15]), 0, 0, 0)
        if preexec is not None:
            preexec()
        if os.read(go_r, 1) != b"g":  # the launcher closed the pipe without releasing: it is ending
            os._exit(0)
        os.close(go_r)
        os.environ.clear()
        os.environ.update(env)
        sys.argv = argv
        result = importlib.import_module(module).main(argv)
        code = int(result or 0)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except KeyboardInterrupt:  # Ctrl-C at the terminal before the node's own handlers: end quietly, as a node does
        code = 0
    except BaseException:  # noqa: BLE001 - a child must end here, never return into the launcher's code
        traceback.print_exc()
        code = 1
    finally:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(code)
