"""riser-hil's supervision of the graph: start the nodes as child processes, follow the run until the plant's
final metrics arrive (or a node dies, the wall limit passes, Ctrl-C), say how to restart a lost controller, and
stop every child it started, by PID."""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from riser_plant.bringup.driver_restart import DRIVERS, driver_restart_hint
from riser_plant.drivers.modbus import bringup as hil_modbus
from riser_plant.bringup.monitor import Monitor
from riser_plant.bringup.child_process import dies_with_parent
from riser_plant.bringup.rt_tuning import fifo_preexec
from riser_plant.bringup import forked, warden
from riser_plant.bringup.twin import TWIN_MODULE, twin_command
from riser_plant.graph import NODES


EXIT_FAILED = 4


# the modules riser-hil may fork (bringup/forked.py) instead of exec: the graph's nodes, the drivers, the twin
FORKABLE = frozenset((*(module for module, _ in NODES.values()), *DRIVERS.values(), TWIN_MODULE))


class Children:
    """The processes this launcher started; only these are ever signalled.

    A node of FORKABLE is forked from this launcher once it has imported the node modules and loaded the run's
    kernels (`warm`), and waits until `release()`; any other command (the Modbus drive emulator, a node
    started after the launcher's ROS context exists) is exec'd as `cmd`."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.procs: dict[str, subprocess.Popen | forked.ForkedChild] = {}
        self.warden: int | None = None  # the PID of the run's warden (bringup/warden.py), if it has one

    def warm(self, params: dict | None, modules: list[str]) -> None:
        """Import `modules` (those about to be forked) and load the run's kernels here, once for all of them."""
        if forked.enabled():
            forked.warm([m for m in modules if m in FORKABLE], params)

    def start(self, name: str, cmd: list[str], env: dict, preexec_fn=None) -> None:
        log_path = self.log_dir / f"{name}.log"
        if cmd[:2] == [sys.executable, "-m"] and cmd[2] in FORKABLE:
            child = forked.fork_node(name, cmd[2], cmd[2:], env, log_path, dies_with_parent(preexec_fn))
            if child is not None:
                self.procs[name] = child
                return
        log = open(log_path, "w")
        self.procs[name] = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env,
                                            stdin=subprocess.DEVNULL, preexec_fn=dies_with_parent(preexec_fn))
        log.close()

    def guard(self) -> None:
        """Start the run's warden over every child (bringup/warden.py) where the children were forked: that is
        before this launcher has a ROS context, when a fork is safe; exec'd nodes rely on their parent-death
        signal alone, as they always have."""
        if any(isinstance(p, forked.ForkedChild) for p in self.procs.values()):
            self.warden = warden.guard(p.pid for p in self.procs.values())

    def release(self) -> None:
        """Let the forked children start their nodes (exec'd ones started at once)."""
        for p in self.procs.values():
            if isinstance(p, forked.ForkedChild):
                p.release()

    def dead(self) -> list[str]:
        return [n for n, p in self.procs.items() if p.poll() is not None]

    def stop(self, grace: float = 5.0) -> None:
        for p in self.procs.values():
            if isinstance(p, forked.ForkedChild) and not p.released:
                p.abandon()  # never started its node: it ends on its own
            elif p.poll() is None:
                p.send_signal(signal.SIGINT)
        deadline = time.monotonic() + grace
        for p in self.procs.values():
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=5)

    @property
    def pids(self) -> dict[str, int]:
        return {n: p.pid for n, p in self.procs.items()}


def ros_env() -> dict:
    """The children's environment: this one (ROS_DOMAIN_ID, discovery range, log dir are inherited)."""
    return dict(os.environ)


def node_command(name: str, param_file: Path, nodes: dict = NODES) -> list[str]:
    """The command line of node `name` (a key of `nodes`, default NODES) loading `param_file`."""
    module, extra = nodes[name]
    cmd = [sys.executable, "-m", module, "--ros-args", "--params-file", str(param_file), "-r", f"__node:={name}"]
    for key, value in extra.items():
        cmd += ["-p", f"{key}:={str(value).lower() if isinstance(value, bool) else value}"]
    return cmd


def start_nodes(args: argparse.Namespace, out: Path, param_file: Path, env: dict, params: dict | None = None) -> Children:
    """The three nodes as child processes loading DIR/params.yaml (the run's `params`, for the kernels they load);
    their PIDs in DIR/logs/pids.json. Forked ones wait for Children.release()."""
    children = Children(out / "logs")
    external = set(getattr(args, "external", ()))
    if getattr(args, "composed", False):  # the same three nodes in one process (riser_plant/bringup/twin.py)
        children.warm(params, [TWIN_MODULE])
        children.start("twin", twin_command(param_file), env, fifo_preexec(args.rt_priority))
        children.guard()
        (out / "logs" / "pids.json").write_text(json.dumps(children.pids) + "\n")
        return children
    nodes = NODES
    if getattr(args, "actuator", "backlash") == "modbus":  # the drive (emulator) first, then modbus_thruster
        nodes = hil_modbus.driver_nodes(args, NODES, children, out, param_file, env)
    children.warm(params, [module for name, (module, _) in nodes.items() if name not in external])
    for name in nodes:
        cmd = node_command(name, param_file, nodes)
        if name in external:  # started by the user on the other host: say how, then wait for it like the others
            print(f"riser-hil: waiting for the external {name}: {' '.join(cmd)}", file=sys.stderr, flush=True)
            continue
        children.start(name, cmd, env, fifo_preexec(args.rt_priority))
    children.guard()
    (out / "logs" / "pids.json").write_text(json.dumps(children.pids) + "\n")
    return children


@contextlib.contextmanager
def interrupt_flag():
    """SIGINT/SIGTERM set flag["set"] instead of raising, so the run stops cleanly and writes what it has."""
    flag = {"set": False}
    previous = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)

    def on_signal(signum, frame):
        flag["set"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        yield flag
    finally:
        signal.signal(signal.SIGINT, previous[0])
        signal.signal(signal.SIGTERM, previous[1])


def wall_limit(args: argparse.Namespace, params: dict) -> float:
    """How long the launcher waits for the end of the run [s of wall time] (--timeout, or generous)."""
    rtf = float(params["hil.real_time_factor"])
    return args.timeout or (120.0 + (args.duration / rtf if args.mode == "realtime" else 60.0 * args.duration))


def follow_run(executor, mon: Monitor, children: Children, args: argparse.Namespace, limit: float, flag: dict,
               out: Path) -> int:
    """Spin the monitor until the plant's final metrics arrive, showing progress; returns the exit status
    (0, or 130 on Ctrl-C, EXIT_FAILED if a node died or the time limit passed)."""
    from riser_core.cli.common import Progress

    t0 = time.monotonic()
    # a line every 2 s also when stderr is not a terminal: it is the run's log, and tools follow it
    progress = Progress(args.duration, "simulated", "s", f"x real time ({args.mode})", quiet=args.quiet, after=0.0,
                        every=2.0)
    lost: set[str] = set()
    while not mon.done:
        executor.spin_once(timeout_sec=0.05)
        mon.arm()
        now = time.monotonic()
        if flag["set"]:
            print("riser-hil: interrupted: stopping the graph and writing what was received", file=sys.stderr)
            return 130
        dead = children.dead()
        for name in set(dead) & RESTARTABLE - lost:  # the plant runs on; the driver's or the plant's timeout
            lost.add(name)  # stops the thrust (docs/command_path.md)
            mon.lost[name] = mon.rows.last_t
            print(restart_hint(name, children.procs[name].returncode, mon.rows.last_t, out), file=sys.stderr, flush=True)
        dead = [n for n in dead if n not in RESTARTABLE]
        if dead:
            print(f"riser-hil: error: node(s) {', '.join(dead)} exited early; see {out / 'logs'}", file=sys.stderr)
            return EXIT_FAILED
        if now - t0 > limit:
            print(f"riser-hil: error: no end of run after {limit:.0f} s wall; stopping", file=sys.stderr)
            return EXIT_FAILED
        progress.update(mon.rows.last_t)
    progress.close(mon.rows.last_t)
    return 0


RESTARTABLE = {"controller", *DRIVERS}  # a node whose loss the graph survives (docs/failure_behaviour.md, "Crash and restart")


def restart_command(out: Path) -> str:
    """How a user restarts the controller of a run in DIR, resuming its checkpoint."""
    return (f"ros2 run riser_controller controller --ros-args --params-file {out / 'params.yaml'} "
            "-p hil.resume:=true")


def restart_hint(name: str, status: int | None, t: float, out: Path) -> str:
    if name in DRIVERS:
        return driver_restart_hint(name, status, t, out)
    return (f"riser-hil: warning: {name} exited (status {status}) near t = {t:.2f} s; the actuator's watchdog "
            f"holds zero thrust and the plant runs on. Restart it, resuming its checkpoint, with:\n  "
            f"{restart_command(out)}\n  (without ros2: {sys.executable} -m riser_controller.controller_node "
            f"--ros-args --params-file {out / 'params.yaml'} -p hil.resume:=true)")


def drain(executor, seconds: float = 0.3, until=None, longest: float = 0.0) -> None:
    """Take in what is still in flight; then, up to `longest` s in all, until `until()` holds."""
    start = time.monotonic()
    while time.monotonic() - start < seconds or (until is not None and not until()
                                                 and time.monotonic() - start < longest):
        executor.spin_once(timeout_sec=0.05)
