"""What riser-hil writes and prints at the end of a run: trace.csv, summary.json (with timing, scheduling,
diagnostics and start-up figures), field.npz, the figures and the final report lines."""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from riser_core.runs.simulation import Result
from riser_core.sampling import SampleGrid
from riser_plant.assemble import assemble
from riser_plant.bringup.monitor import Monitor
from riser_plant.bringup.twin import process_start
from riser_plant.graph import NODES


def node_positions(params: dict) -> np.ndarray:
    """s_i [m] of the grid the plant integrates."""
    return np.linspace(0.0, float(params["riser.w"]), int(params["grid.segments"]) + 1)


def run_label(params: dict, args: argparse.Namespace) -> str:
    """The run's name in summary.json, the figures and the final line."""
    return f"{params['control.controller']} ({args.mode})"


def write_results(mon: Monitor, params: dict, args: argparse.Namespace, out: Path, wall: float,
                  scheduling: dict, startup: dict) -> Result:
    """trace.csv, summary.json (with the HIL timing, scheduling and start-up), field.npz and the figures."""
    from riser_core.tables.layouts import TIMING
    from riser_core.runs.outputs import write_outputs

    from riser_core.faults import Faults

    result = assemble(mon.rows, params, node_positions(params), wall)
    label = run_label(params, args)
    faults = Faults.from_params(params, scenario_period(params))
    result.faults = faults.summary()
    for f, name in zip(result.faults, faults.labels()):
        f["samples_applied"] = int(mon.faults.get(name, 0))  # as the plant and the actuator reported it
    timing = {name: v for name, v in (mon.rows.metrics or {}).items() if name in TIMING.names and name != "done"}
    write_outputs(result, out, label, {"hil": {"mode": args.mode, "launcher_wall_s": wall, "plant": timing,
                                               "scheduling": scheduling, "cpu_latency_qos": bool(args.cpu_latency_qos),
                                               "composed": bool(getattr(args, "composed", False)),
                                               "actuator": getattr(args, "actuator", "backlash"),
                                               "external": sorted(getattr(args, "external", ())),
                                               "lost_nodes": mon.lost,
                                               **startup},
                                       "diagnostics": diagnostics_summary(mon, args)})
    if not args.no_figures and len(result.trace) > 1:
        from riser_core.runs.figures import run_figures  # matplotlib (0.3 s): only for a run that draws

        run_figures(result, out, label)
    return result


def scenario_period(params: dict) -> float:
    """The control (= sensor sample) period of the graph [s]."""
    return SampleGrid.from_params(params, duration=0.0).period


def expected_nodes(args: argparse.Namespace) -> list[str]:
    """The nodes whose /diagnostics the health line lists (STALE if one never reported)."""
    return [*NODES, *(["recorder"] if args.record else [])]


def diagnostics_summary(mon: Monitor, args: argparse.Namespace) -> dict:
    """summary.json "diagnostics": each node's last status (level as a name too), the worst level it reported
    during the run, and the health line."""
    dg, nodes = mon.dg, {}
    for name in sorted(set(expected_nodes(args)) | set(mon.health)):
        st = mon.health.get(name)
        worst = mon.health_worst.get(name, dg.STALE)
        nodes[name] = ({"level": "STALE", "message": "no report", "worst": "STALE"} if st is None else
                       {**st, "level": dg.LEVEL_NAMES[st["level"]], "worst": dg.LEVEL_NAMES[worst]})
    return {"health": dg.health_line(mon.health, expected_nodes(args), mon.health_worst), "nodes": nodes}


def startup_figures(mon: Monitor) -> dict:
    """startup_s: wall seconds from this launcher's process start (interpreter and imports included) to the
    first plant state (sample 0) received; riser_plant.bringup.twin.process_start measures the process start."""
    t0, nan = process_start(), float("nan")
    first, spawned = mon.first_row_wall, mon.spawned_wall
    return {"startup_s": (first - t0) if first is not None else nan,
            "startup": {"nodes_started_s": (spawned - t0) if spawned is not None else nan,
                        "first_sample_s": (first - t0) if first is not None else nan}}


def report(result: Result, mon: Monitor, args: argparse.Namespace, out: Path, wall: float, startup: dict) -> None:
    m, lat = result.metrics, mon.rows.metrics or {}
    print(f"{run_label(result.params, args)}: {m.duration:g} s simulated in {wall:.1f} s wall ({m.duration / max(wall, 1e-9):.2f}x real time); "
          f"p(w,end) = {m.final_p_tip:.3f} m, max |tau| = {m.max_abs_tau:.3e} N; late samples "
          f"{int(lat.get('late_samples', 0))}, latency p50 {1e3 * lat.get('latency_p50', np.nan):.3f} ms, "
          f"p99 {1e3 * lat.get('latency_p99', np.nan):.3f} ms; start-up {startup['startup_s']:.2f} s")
    for f in result.faults:
        print(f"fault injected: {f['label']}: {f['samples_applied']} samples")
    print(mon.dg.health_line(mon.health, expected_nodes(args), mon.health_worst))
    print(f"results in {out}/ (trace.csv, summary.json, field.npz, params.yaml, logs/"
          f"{', *.png' if not args.no_figures else ''}){f'; bag in {args.record}' if args.record else ''}")
