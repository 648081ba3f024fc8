"""The run's warden: a small process that outlives its launcher long enough to end what the launcher started.

Every node riser-hil starts asks the kernel for a SIGTERM when the launcher dies (bringup/child_process.py), and
answers it with its ordered shutdown. A node whose shutdown does not end (a wait that never returns) would then
keep running with nobody left to kill it. The warden watches the launcher and each child through pidfds (a
pidfd names one process, never a later one that reuses its PID): when the launcher is gone, it gives the children
`grace` seconds to end on their own and SIGKILLs those still running. It ends by itself as soon as every child
has ended, so after a normal stop (the launcher stops its children first) it is gone at once.

It is forked from the launcher (no exec: it runs only the loop below) and forked once more, so that init adopts
it and the launcher never has a zombie to reap; it keeps no file of the launcher open (a pipe the launcher's
caller reads would otherwise not close), ignores SIGINT (a Ctrl-C at the terminal reaches the whole process group;
the nodes handle it) and is named `riser-warden` (ps -o comm).
"""
from __future__ import annotations

import ctypes
import os
import select
import signal
import time
from collections.abc import Iterable

from riser_plant.bringup import forked

GRACE_S = 10.0  # after the launcher's death: twice a node's own stop bound (riser-hil waits 5 s, then SIGKILLs)
NAME = b"riser-warden"


def guard(pids: Iterable[int], grace: float = GRACE_S) -> int | None:
    """Start a warden over the processes `pids` (this process's children, not yet reaped) and return its PID; None
    where pidfds are not available (Linux < 5.3), and then the children rely on their parent-death signal alone."""
    pids = list(pids)
    if not pids or not hasattr(os, "pidfd_open"):
        return None
    try:  # opened here, by the parent: a child not yet reaped keeps its PID, so each pidfd is that child's
        fds = [os.pidfd_open(pid) for pid in pids]
        launcher = os.pidfd_open(os.getpid())
    except OSError:
        return None
    told_r, told_w = os.pipe()
    try:
        middle = forked.fork()
        if middle == 0:
            try:
                os.close(told_r)
                warden = forked.fork()
                if warden == 0:
                    os.close(told_w)
                    _watch(launcher, fds, grace)
                else:
                    os.write(told_w, str(warden).encode())
            finally:
                os._exit(0)
        os.close(told_w)
        told_w = -1
        os.waitpid(middle, 0)  # the middle process ends at once; the warden, its child, belongs to init
        with os.fdopen(told_r, "rb") as told:
            told_r = -1
            text = told.read().decode()
        return int(text) if text else None
    finally:
        for fd in (launcher, *fds, told_r, told_w):
            if fd >= 0:
                os.close(fd)


def _watch(launcher: int, fds: list[int], grace: float) -> None:
    keep = {launcher, *fds}
    null = os.open(os.devnull, os.O_RDWR)
    for std in (0, 1, 2):
        os.dup2(null, std)
    for name in os.listdir("/proc/self/fd"):  # the launcher's files (logs, pipes, sockets): not the warden's
        fd = int(name)
        if fd > 2 and fd not in keep:
            try:
                os.close(fd)
            except OSError:
                pass
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    forked._libc.prctl(forked.PR_SET_NAME, ctypes.c_char_p(NAME), 0, 0, 0)
    live, deadline = set(fds), None
    while live:
        watched = list(live) if deadline is not None else [launcher, *live]
        timeout = None if deadline is None else max(0.0, deadline - time.monotonic())
        ready, _, _ = select.select(watched, [], [], timeout)
        if launcher in ready and deadline is None:  # the launcher ended: its children have `grace` seconds
            deadline = time.monotonic() + grace
        live.difference_update(ready)
        if deadline is not None and time.monotonic() >= deadline:
            for fd in live:
                try:
                    signal.pidfd_send_signal(fd, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            return
