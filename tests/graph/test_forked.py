"""riser_plant.bringup.forked: node processes forked from a warmed launcher.

The forking runs in a fresh interpreter of its own (a launcher with one thread, as riser-hil is when it forks;
a pytest-xdist worker has more, and fork_node refuses those). Its children run a stand-in node module written
here, whose main(argv) records what it was given; the real nodes forked by riser-hil are exercised by every
riser-hil test (equality with the headless run, crash and restart, stopping the launcher)."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from rosutil import pid_alive

NODE = '''
import json, os, sys, time
from pathlib import Path

def main(argv):
    mode = argv[1]
    print(f"stand-in node {mode} printing to its log")
    with open("/proc/self/comm") as fh:
        comm = fh.read().strip()
    Path(os.environ["OUT_DIR"], mode + ".json").write_text(json.dumps(
        {"argv": argv, "sys_argv": sys.argv, "env": os.environ.get("ONLY_IN_CHILD"), "ppid": os.getppid(),
         "comm": comm}))
    if mode == "exit3":
        return 3
    if mode == "wait":
        time.sleep(120)
    if mode == "raise":
        raise RuntimeError("a node that fails")
    if mode in ("polite", "stubborn"):  # the launcher's death signal: one ends, the other stays
        import signal

        def on_term(signum, frame):
            print(f"{mode}: SIGTERM", flush=True)
            if mode == "polite":
                raise SystemExit(0)

        signal.signal(signal.SIGTERM, on_term)
        Path(os.environ["OUT_DIR"], mode + ".ready").write_text(str(os.getpid()))
        while True:
            time.sleep(0.1)
    return 0
'''

LAUNCHER = '''
import json, os, signal, sys, time
from pathlib import Path
from riser_plant.bringup import forked

out = Path(sys.argv[1])
env = dict(os.environ, ONLY_IN_CHILD="yes", OUT_DIR=str(out))
kids = {mode: forked.fork_node(f"node_{mode}_with_a_long_name", "standin_node", ["standin_node", mode], env,
                               out / f"{mode}.log")
        for mode in ("exit3", "wait", "raise", "never")}
assert all(k is not None for k in kids.values())
kids["never"].abandon()  # never released: ends without running its node
for mode in ("exit3", "wait", "raise"):
    kids[mode].release()
deadline = time.monotonic() + 60
while not (out / "wait.json").exists():
    assert time.monotonic() < deadline, "the released child never ran its node"
    time.sleep(0.02)
kids["wait"].send_signal(signal.SIGKILL)
codes = {mode: k.wait(timeout=60) for mode, k in kids.items()}
print(json.dumps({"codes": codes, "launcher": os.getpid(), "pids": {m: k.pid for m, k in kids.items()}}))
'''


def launch(tmp_path: Path, launcher: str, *args: str) -> subprocess.CompletedProcess:
    """Run `launcher` (a script) in a fresh interpreter beside the stand-in node module, forking on; its first
    argument is the output folder tmp_path/out."""
    (tmp_path / "standin_node.py").write_text(NODE)
    (tmp_path / "launcher.py").write_text(launcher)
    out = tmp_path / "out"
    out.mkdir()
    env = {"PYTHONPATH": f"{tmp_path}:" + ":".join(p for p in sys.path if p), "PATH": "/usr/bin:/bin",
           "RISER_HIL_FORK": "1"}
    return subprocess.run([sys.executable, str(tmp_path / "launcher.py"), str(out), *args], capture_output=True,
                          text=True, timeout=120, env=env, cwd=tmp_path)


def test_forked_children_run_the_modules_main_with_their_own_log_status_and_name(tmp_path):
    res = launch(tmp_path, LAUNCHER)
    out = tmp_path / "out"
    assert res.returncode == 0, res.stdout + res.stderr
    result = json.loads(res.stdout.strip().splitlines()[-1])
    # exit statuses as subprocess.Popen gives them: the node's return value, -9 for SIGKILL, 1 for an exception,
    # 0 for a child never released
    assert result["codes"] == {"exit3": 3, "wait": -9, "raise": 1, "never": 0}
    for mode in ("exit3", "wait", "raise"):
        seen = json.loads((out / f"{mode}.json").read_text())
        assert seen["argv"] == seen["sys_argv"] == ["standin_node", mode]
        assert seen["env"] == "yes" and seen["ppid"] == result["launcher"]
        assert seen["comm"] == f"node_{mode}_with_a_long_name"[:15]  # the kernel keeps 15 bytes
        assert f"stand-in node {mode} printing to its log" in (out / f"{mode}.log").read_text()
    assert not (out / "never.json").exists() and (out / "never.log").read_text() == ""
    assert "RuntimeError: a node that fails" in (out / "raise.log").read_text()
    (out / "raise.log").unlink()  # the one traceback this test asks for: read, not left for the log check
    assert "stand-in" not in res.stdout  # nothing of a child's output reaches the launcher's


def test_fork_is_refused_once_the_launcher_has_a_second_thread_and_is_off_by_default(tmp_path):
    code = textwrap.dedent('''
        import os, threading, time
        from riser_plant.bringup import forked
        assert forked.enabled()
        t = threading.Thread(target=time.sleep, args=(5,), daemon=True)
        t.start()
        print(forked.fork_node("x", "json", ["json"], {}, "/dev/null") is None)
        os.environ["RISER_HIL_FORK"] = "0"
        print(forked.enabled())
        os.environ.pop("RISER_HIL_FORK")
        print(forked.enabled())
    ''')
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         env={"PYTHONPATH": ":".join(p for p in sys.path if p), "PATH": "/usr/bin:/bin",
                              "RISER_HIL_FORK": "1"})
    assert res.stdout.split() == ["True", "False", "False"], res.stdout + res.stderr


KILLED_LAUNCHER = '''
import json, os, signal, sys, time
from pathlib import Path
from riser_plant.bringup import forked, warden
from riser_plant.bringup.child_process import dies_with_parent

out = Path(sys.argv[1])
env = dict(os.environ, OUT_DIR=str(out))
kids = {mode: forked.fork_node(mode, "standin_node", ["standin_node", mode], env, out / f"{mode}.log",
                               dies_with_parent())
        for mode in ("polite", "stubborn")}
guard = warden.guard([k.pid for k in kids.values()], grace=float(sys.argv[2]))
for k in kids.values():
    k.release()
deadline = time.monotonic() + 60
while not all((out / f"{mode}.ready").exists() for mode in kids):
    assert time.monotonic() < deadline, "a released child never ran its node"
    time.sleep(0.02)
print(json.dumps({"pids": {m: k.pid for m, k in kids.items()}, "warden": guard}), flush=True)
if sys.argv[3] == "die":
    os.kill(os.getpid(), signal.SIGKILL)
for k in kids.values():  # a launcher that stops its children itself
    k.kill()
    k.wait(timeout=30)
'''


def _run_launcher(tmp_path, grace: float, how: str) -> tuple[subprocess.CompletedProcess, dict]:
    res = launch(tmp_path, KILLED_LAUNCHER, str(grace), how)
    assert res.stdout.strip(), res.stderr
    return res, json.loads(res.stdout.strip().splitlines()[-1])


def _gone(pids, within: float) -> list[int]:
    deadline = time.monotonic() + within
    while any(map(pid_alive, pids)) and time.monotonic() < deadline:
        time.sleep(0.05)
    return [p for p in pids if pid_alive(p)]


def test_a_child_that_ignores_its_launchers_death_is_killed_by_the_warden_after_the_grace(tmp_path):
    res, seen = _run_launcher(tmp_path, 2.0, "die")
    assert res.returncode == -9, res.stderr
    pids, guard = seen["pids"], seen["warden"]
    assert guard is not None and pid_alive(guard) and Path(f"/proc/{guard}/comm").read_text().strip() == "riser-warden"
    try:
        assert not _gone([pids["polite"]], 30), "the polite child did not end on its parent-death SIGTERM"
        # the stubborn one had its SIGTERM and stayed (its handler returns): only the warden ends it
        log = tmp_path / "out" / "stubborn.log"
        deadline = time.monotonic() + 30
        while "stubborn: SIGTERM" not in log.read_text():
            assert time.monotonic() < deadline, "the stubborn child never had its parent-death SIGTERM"
            time.sleep(0.05)
        assert not _gone([pids["stubborn"]], 30), "the warden did not kill the child that stayed"
        assert not _gone([guard], 10), "the warden outlived the children it guards"
    finally:
        for pid in (*pids.values(), guard):
            if pid_alive(pid):
                os.kill(pid, signal.SIGKILL)
    assert "polite: SIGTERM" in (tmp_path / "out" / "polite.log").read_text()


def test_the_warden_ends_with_the_children_after_a_normal_stop(tmp_path):
    res, seen = _run_launcher(tmp_path, 60.0, "stop")
    assert res.returncode == 0, res.stderr
    guard = seen["warden"]
    try:
        # the launcher killed its children and exited: the warden goes at once, not after its 60 s grace
        assert not _gone([guard], 20), "the warden stayed after every child had ended"
    finally:
        if pid_alive(guard):
            os.kill(guard, signal.SIGKILL)


def test_a_child_forked_after_rclpy_has_lttngs_listener_threads_anew(tmp_path):
    """LTTng-UST (loaded with rclpy) starts two listener threads; a fork keeps only the forking thread. forked.fork
    calls LTTng's fork hooks, after which the child has the library's threads again (its state made anew)."""
    code = textwrap.dedent('''
        import os, rclpy
        from riser_plant.bringup import forked
        assert forked._lttng_ust() is not None, "LTTng-UST not found in a process that imported rclpy"
        def threads():
            return len(os.listdir("/proc/self/task"))
        for fork in (os.fork, forked.fork):
            r, w = os.pipe()
            pid = fork()
            if pid == 0:
                os.write(w, str(threads()).encode())
                os._exit(0)
            os.close(w)
            os.waitpid(pid, 0)
            print(fork.__module__, threads(), os.read(r, 16).decode())
    ''')
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         env={"PYTHONPATH": ":".join(p for p in sys.path if p), "PATH": "/usr/bin:/bin",
                              "OPENBLAS_NUM_THREADS": "1"})
    assert res.returncode == 0, res.stderr
    rows = [line.split() for line in res.stdout.splitlines()]
    (_, parent, plain), (_, _, hooked) = rows
    assert int(parent) >= 2  # the main thread and LTTng's listener(s): one per session daemon it may reach
    assert int(plain) == 1 and int(hooked) == int(parent)
