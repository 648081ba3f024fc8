"""riser_plant.bringup.forked: node processes forked from a warmed launcher.

The forking runs in a fresh interpreter of its own (a launcher with one thread, as riser-hil is when it forks;
a pytest-xdist worker has more, and fork_node refuses those). Its children run a stand-in node module written
here, whose main(argv) records what it was given; the real nodes forked by riser-hil are exercised by every
riser-hil test (equality with the headless run, crash and restart, stopping the launcher)."""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap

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


def test_forked_children_run_the_modules_main_with_their_own_log_status_and_name(tmp_path):
    (tmp_path / "standin_node.py").write_text(NODE)
    (tmp_path / "launcher.py").write_text(LAUNCHER)
    out = tmp_path / "out"
    out.mkdir()
    env = {"PYTHONPATH": f"{tmp_path}:" + ":".join(p for p in sys.path if p), "PATH": "/usr/bin:/bin",
           "RISER_HIL_FORK": "1"}
    res = subprocess.run([sys.executable, str(tmp_path / "launcher.py"), str(out)], capture_output=True, text=True,
                         timeout=120, env=env, cwd=tmp_path)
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
        os.environ.pop("RISER_HIL_FORK")
        print(forked.enabled())
    ''')
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         env={"PYTHONPATH": ":".join(p for p in sys.path if p), "PATH": "/usr/bin:/bin",
                              "RISER_HIL_FORK": "1"})
    assert res.stdout.split() == ["True", "False"], res.stdout + res.stderr
