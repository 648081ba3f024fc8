# PYTHON_ARGCOMPLETE_OK
"""`riser-hil`: start plant, backlash actuator and controller as separate ROS 2 processes and run a scenario.

    riser-hil --mode lockstep|realtime --duration S --out DIR [--force] [--controller NAME] [--control-period S]
              [--params FILE.yaml ...] [--set key=value ...] [--rtf X] [--output-period S] [--no-figures]
              [--record BAG] [--live [PORT]] [--rt-priority N] [--cpu-latency-qos] [--faults FILE.yaml] [--external NODE ...]
              [--actuator backlash|modbus [--modbus-address HOST:PORT]]

(there is no `ros2 launch` on PyPI; `launch/hil.launch.py` starts the same graph on a full ROS 2 install).
It resolves the parameters as `riser-sim run` does, on top of thruster.yaml (adaptive_inverse_hil at 10 ms
with the thruster limits) when neither --controller nor --control-period is given, writes them to
DIR/params.yaml (a ROS 2 parameter file every node loads), warns in one line if the controller is known to
diverge at the chosen period, starts the three nodes, waits until the graph is connected (the plant
starts by itself once the sensors, the thrust and this launcher's monitors are matched), shows progress,
and at the end (or on Ctrl-C) stops every child it started, by PID, and writes trace.csv, summary.json,
field.npz and the figures from what it received on the monitoring topics. `--external NODE` leaves NODE to
be started elsewhere (another host, loading DIR/params.yaml; docs/across_hosts.md).
"""
from __future__ import annotations

import argparse
import contextlib
import sys
import time
from pathlib import Path
from collections.abc import Sequence

from riser_core.cli.common import (EXIT_BAD_INPUT, EXIT_DIVERGED, HIL_DEFAULT_PARAMS, ErrorParser, add_scenario_args,
                                   examples, refuse_existing, resolve_params)
from riser_core.errors import RiserError
from riser_core.params import merge, to_ros_yaml
from riser_core.runs.simulation import Scenario
from riser_core.tables import registry
from riser_plant.bringup.command_key import run_key
from riser_plant.drivers.modbus import bringup as hil_modbus
from riser_plant.bringup.monitor import Monitor
from riser_plant.bringup.results import expected_nodes, report, startup_figures, write_results
from riser_plant.bringup.rt_tuning import CpuLatencyRequest, check_fifo, scheduling_of
from riser_plant.bringup import forked
from riser_plant.bringup.supervisor import EXIT_FAILED, drain, follow_run, interrupt_flag, ros_env, start_nodes, wall_limit
from riser_plant.graph import NODES
from riser_plant.live_node import add_live_args, start_live


def build_parser() -> argparse.ArgumentParser:
    p = ErrorParser(prog="riser-hil", description="Run the vessel-riser graph (plant, actuator, controller) as ROS 2 processes.",
                    epilog=examples("riser-hil --duration 20 --out results/hil",
                                    "riser-hil --mode realtime --duration 60 --record results/hil_rt.bag --out results/hil_rt",
                                    "riser-hil --params thruster.yaml sensors.yaml --duration 30 --live --out results/hil_live"))
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                   help="lockstep: the plant waits for each thrust (reproduces riser-sim bit for bit); realtime: paced "
                        "by the wall clock")
    p.add_argument("--rtf", type=float, help="realtime mode: real-time factor (simulated s per wall s)")
    p.add_argument("--record", type=Path, metavar="BAG", help="also record the run into a rosbag2 (MCAP) folder")
    add_live_args(p)  # --live [PORT], --live-host, --live-scheduling: the Foxglove bridge (live_node.py)
    p.add_argument("--timeout", type=float, default=0.0, help="give up after this many wall seconds (0: automatic)")
    p.add_argument("--rt-priority", type=int, default=0, metavar="N",
                   help="run plant, actuator and controller with SCHED_FIFO priority N (1-99; needs CAP_SYS_NICE)")
    p.add_argument("--cpu-latency-qos", action="store_true",
                   help="hold /dev/cpu_dma_latency at 0 during the run (idle CPUs poll: fast wake-ups)")
    p.add_argument("--composed", action="store_true",
                   help="run plant, actuator and controller composed in one process (riser-twin, one executor)")
    p.add_argument("--external", action="append", default=[], choices=tuple(NODES), metavar="NODE",
                   help="do not start NODE (plant, backlash_actuator or controller): it runs elsewhere, e.g. on "
                        "another host, loading DIR/params.yaml; repeatable (docs/across_hosts.md)")
    add_scenario_args(p, with_controller=True, hil=True)
    hil_modbus.add_args(p)  # --actuator backlash|modbus, --modbus-address
    return p


def run_hil(args: argparse.Namespace) -> int:
    if args.composed and args.external:
        raise RiserError("--external and --composed exclude each other: the composed graph is one process")
    params = resolve_params(args, HIL_DEFAULT_PARAMS)  # neither --controller nor --control-period: thruster.yaml
    # the plant starts once this launcher (and the recorder, if any) subscribe to its state
    hil = {"hil.mode": args.mode, "hil.duration": float(args.duration),
           "hil.expected_monitors": 2 if args.record else 1}
    if args.rtf is not None:
        hil["hil.real_time_factor"] = args.rtf
    params = merge(params, hil, "riser-hil")
    params = hil_modbus.check_args(args, params)
    if params["hil.resume"]:
        raise RiserError("hil.resume is for restarting a controller into the running graph of a run "
                         "(docs/failure_behaviour.md), not for starting one: start riser-hil without it")

    if float(params["control.period"]) == 0.0:
        raise RiserError("riser-hil needs --control-period > 0 (the sensor sample period of the graph), e.g. 0.001")
    scenario = Scenario(params, args.duration)  # validates everything (stability, periods, controller) first
    warning = registry.divergence_warning(params, scenario.control_period)
    if warning:
        print(f"riser-hil: {warning}", file=sys.stderr, flush=True)
    if args.rt_priority:
        check_fifo(args.rt_priority)
    if args.record is not None and args.record.exists():
        raise RiserError(f"--record {args.record}: exists already; a bag is never overwritten: choose a new path")
    if args.record is not None:
        from riser_plant.rosbag2 import check_bag_parent

        check_bag_parent(args.record, "--record")
    from riser_core.runs.outputs import prepare_output_dir

    refuse_existing(args.out, args.force)
    out: Path = prepare_output_dir(args.out)
    (out / "logs").mkdir(exist_ok=True)
    if params["faults.file"]:  # the run keeps its own copy of the faults file, which every node loads
        import shutil

        if Path(str(params["faults.file"])).resolve() != (out / "faults.yaml").resolve():
            shutil.copyfile(str(params["faults.file"]), out / "faults.yaml")
        params = merge(params, {"faults.file": str((out / "faults.yaml").resolve())}, "riser-hil")
    param_file = out / "params.yaml"
    if not params["hil.checkpoint"]:  # a restarted controller resumes from here (docs/failure_behaviour.md, "Crash and restart")
        default = (out / "controller.checkpoint.json").resolve()
        params = merge(params, {"hil.checkpoint": str(default)}, "riser-hil")
        with contextlib.suppress(FileNotFoundError):
            default.unlink()  # a previous run's checkpoint in this folder is not this run's
    params = merge(params, {"hil.command_key": run_key(params, out)}, "riser-hil")  # commands signed with it
    param_file.write_text(to_ros_yaml(params))
    with CpuLatencyRequest(0) if args.cpu_latency_qos else contextlib.nullcontext():
        return _run_graph(args, params, out, param_file)


def unpublished_topics(args: argparse.Namespace, params: dict) -> tuple[str, ...]:
    """Contract topics this run's own nodes will not publish, so the recorder does not wait for them: the
    estimated profile without a Kalman estimator (a controller started elsewhere may publish it: kept)."""
    from riser_core.control.estimator import estimator_name
    from riser_msgs_py import contract as c

    if "controller" in (args.external or []):
        return ()
    kalman = estimator_name(params, str(params["control.controller"])) == "kalman"
    return () if kalman else (c.ESTIMATE_PROFILE,)


def _run_graph(args: argparse.Namespace, params: dict, out: Path, param_file: Path) -> int:
    """Start the nodes (and the recorder), follow the run, stop every child, write and report the results."""
    import rclpy
    from rclpy.node import Node

    from riser_msgs_py.dds_profile import use_project_profile
    from riser_msgs_py.node_utils import make_executor

    use_project_profile()  # this launcher's participant and every child's (they inherit the environment)
    env = ros_env()
    # this launcher's participant and monitor first, the nodes after: DDS discovery is fast when the newcomer
    # finds the others already there, and 2-3 s slower when two participants start at the same moment. Forked
    # nodes (bringup/forked.py, RISER_HIL_FORK=1) are forked before this process has a ROS context and wait
    # until it has one
    children = start_nodes(args, out, param_file, env, params) if forked.enabled() else None
    try:
        rclpy.init(args=None)
        node = Node("riser_hil")
        mon = Monitor(node)
        executor = make_executor()
        executor.add_node(node)
    except BaseException:
        if children is not None:
            children.stop()
        raise
    if children is None:
        children = start_nodes(args, out, param_file, env, params)
    children.release()
    mon.spawned_wall = time.monotonic()
    scheduling = {name: "{} {}".format(*scheduling_of(pid)) for name, pid in children.pids.items()}
    recorder = live = None
    t0 = time.monotonic()
    try:
        with interrupt_flag() as flag:
            if args.record is not None:
                from riser_plant.bringup.recording import start_recorder

                recorder = start_recorder(args.record, out / "logs", env, params_file=param_file,
                                          exclude=unpublished_topics(args, params),
                                          expect_reports=[n for n in NODES if n not in (args.external or [])])
            live = start_live(args, out / "logs", env, param_file)
            status = follow_run(executor, mon, children, args, wall_limit(args, params), flag, out)
            wall = time.monotonic() - t0
            # and a /diagnostics report from every node (one a second: a short run may end before the first)
            drain(executor, until=lambda: set(expected_nodes(args)) <= set(mon.health), longest=1.5)
    finally:
        if recorder is not None:
            recorder.stop()
        if live is not None:
            live.stop()
        children.stop()
        executor.shutdown()
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    if not mon.rows.plant:
        print("riser-hil: error: nothing was received from the plant", file=sys.stderr)
        return status or EXIT_FAILED
    startup = startup_figures(mon)  # once: summary.json and the final line report the same figure
    result = write_results(mon, params, args, out, wall, scheduling, startup)
    report(result, mon, args, out, wall, startup)
    if result.diverged_at is not None:
        print(f"riser-hil: error: the closed loop diverged at t = {result.diverged_at:.4g} s", file=sys.stderr)
        return EXIT_DIVERGED
    return status


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return run_hil(args)
    except RiserError as exc:
        print(f"riser-hil: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
