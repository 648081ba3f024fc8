# PYTHON_ARGCOMPLETE_OK
"""`riser-sim`: headless runs and controller comparisons of the vessel-riser digital twin.

    riser-sim run --controller NAME --duration S --out DIR [--force] [--control-period S] [--segments N] [--dt S]
                  [--integrator fd|exact] [--params FILE.yaml ...] [--set key=value ...] [--faults FILE.yaml]
                  [--output-period S] [--no-figures] [--quiet]
    riser-sim compare --duration S --out DIR [--force] [--params ...] [--set ...] [--faults FILE.yaml] [--no-figures]
    riser-sim params [--params ...] [--set ...] [--template]
                                                       print the resolved parameters as a ROS parameter file
                                                       (--template: every key commented from the descriptor table)
    riser-sim controllers                              print the table of controllers (from the registry)
    riser-sim gains [--controller NAME] [--params ...] [--set design.xi=...] [--objective bound|rate|margin]
                    [--as-printed] [--json]            the paper's design conditions (32), (42)-(47), iota, (54)
    riser-sim sweep SPEC.yaml --out DIR [--workers N | --scheduler tcp://HOST:PORT] [--force] [--no-figures]
    riser-sim sweep --print-example                    a robustness sweep on every core or a Dask cluster (sweep.py)

Every tool: --version, defaults and examples in --help, `--params A B` (or repeated), shell completion
(`eval "$(register-python-argcomplete riser-sim)"`). An existing, non-empty --out is refused unless --force.
Errors are one line on stderr and exit status 2 (bad input) or 3 (the closed loop diverged; what was
computed up to then is still written). `gains` exits 1 when a design condition does not hold.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from collections.abc import Sequence
from typing import TYPE_CHECKING

from ..tables import registry
from ..errors import RiserError
from ..params import Params, load_params, merge, to_ros_yaml, to_template_yaml
from .common import (EXIT_BAD_INPUT, EXIT_DIVERGED, ErrorParser, Progress, add_params_arg, add_scenario_args, add_set_arg,
                     examples, refuse_existing, resolve_params)

if TYPE_CHECKING:  # the run modules import numba: loaded only by the commands that simulate (--help, params and
    from ..runs.simulation import Result  # bad parameters answer in a tenth of the time)

# `compare` runs: label -> parameter overrides on top of the user's parameters (from the registry's specs)
COMPARE_RUNS: dict[str, dict[str, object]] = registry.compare_runs()

METRIC_COLUMNS = (
    ("max_abs_p", "max |p| [m]", ".3f"), ("max_abs_p_tip", "max |p(w)| [m]", ".3f"),
    ("rms_p_tip", "RMS p(w) last window [m]", ".3f"), ("final_p_tip", "p(w,end) [m]", ".3f"),
    ("settle_time", "settle [s]", ".1f"), ("max_abs_tau", "max |tau| [N]", ".3e"),
    ("max_abs_gamma", "max |gamma| [N]", ".3e"), ("int_tau2", "int tau^2 [N^2 s]", ".3e"),
)


def build_parser() -> argparse.ArgumentParser:
    parser = ErrorParser(prog="riser-sim", description="Headless vessel-riser simulator (ROS-free core).",
                         epilog=examples("riser-sim run --controller adaptive_inverse_sd --control-period 0.001 "
                                         "--duration 60 --out results/run",
                                         "riser-sim compare --duration 100 --out results/compare",
                                         "riser-sim params --template > my_params.yaml"))
    sub = parser.add_subparsers(dest="command", required=True, parser_class=ErrorParser)
    add_scenario_args(sub.add_parser("run", help="run one controller", epilog=examples(
        "riser-sim run --controller adaptive_inverse_sd --control-period 0.001 --duration 60 --out results/run",
        "riser-sim run --params thruster.yaml sensors.yaml --duration 300 --out results/hil_scenario",
        "riser-sim run --controller he2011 --duration 30 --set he2011.k=1e8 riser.d_a=2e5 --out results/he --force")),
        with_controller=True)
    add_scenario_args(sub.add_parser("compare", help="run every controller on the same scenario", epilog=examples(
        "riser-sim compare --duration 100 --out results/compare",
        "riser-sim compare --duration 60 --params thruster.yaml --no-figures --out results/compare_hil")),
        with_controller=False)
    sub.add_parser("controllers", help="print the table of controllers (markdown, from the registry)",
                   epilog=examples("riser-sim controllers"))
    add_gains_args(sub.add_parser("gains", help="evaluate the paper's design conditions (32), (42)-(47), "
                                  "the decay rate iota and the ultimate bound (54) for a controller's gains",
                                  epilog=examples("riser-sim gains", "riser-sim gains --controller adaptive_inverse_hil "
                                                  "--params thruster.yaml --json",
                                                  "riser-sim gains --set design.xi=1 design.nu5=19.7 --objective rate")))
    from ..sweep.cli import add_sweep_parser

    add_sweep_parser(sub)
    pp = sub.add_parser("params", help="print the resolved parameters (ROS 2 parameter-file format)",
                        epilog=examples("riser-sim params --template > my_params.yaml",
                                        "riser-sim params --params thruster.yaml sensors.yaml",
                                        "riser-sim params --set control.period=0.005 --template"))
    add_params_arg(pp)
    add_set_arg(pp)
    pp.add_argument("--template", action="store_true", help="every key commented with its meaning, unit, allowed "
                    "values, default and the nodes that read it (a parameter file to start from)")
    return parser


def add_gains_args(p: argparse.ArgumentParser) -> None:
    """`riser-sim gains` (design.py): the free constants are design.* parameters (0 = searched)."""
    p.add_argument("--controller", help="adaptive_inverse | adaptive_inverse_sd | adaptive_inverse_hil "
                                        "(default: control.controller of the parameters)")
    add_params_arg(p)
    add_set_arg(p)
    p.add_argument("--objective", choices=("bound", "rate", "margin"), default="bound",
                   help="what the search over the free constants optimises (bound: the ultimate bound (54))")
    p.add_argument("--as-printed", action="store_true", help="(44) and (54) exactly as printed (design.py I2, I3)")
    p.add_argument("--json", action="store_true", help="machine-readable output")


def cmd_gains(args: argparse.Namespace) -> int:
    from ..design import design_report, format_report, report_dict

    rep = design_report(load_params(args.params, args.set), args.controller, args.objective, args.as_printed)
    sys.stdout.write(json.dumps(report_dict(rep), indent=2) + "\n" if args.json else format_report(rep))
    return 0 if rep.evaluation.all_hold else 1


def _run_one(params: Params, duration: float, out: Path, label: str, figures: bool, quiet: bool = False) -> Result:
    """One run into `out`, with the progress line (rate and ETA) on stderr unless `quiet`."""
    from ..runs.figures import run_figures
    from ..runs.outputs import write_outputs
    from ..runs.simulation import Scenario, run

    scenario = Scenario(params, duration)
    warning = registry.divergence_warning(params, scenario.control_period)
    if warning:
        print(f"riser-sim: {warning}", file=sys.stderr, flush=True)
    progress = Progress(duration, "simulated", "s", "x real time", quiet=quiet)
    result = run(scenario, progress=lambda t, t_end, wall: progress.update(t))
    progress.close(result.metrics.duration)
    write_outputs(result, out, label)
    if figures:
        run_figures(result, out, label)
    return result


def _divergence_message(result: Result, label: str) -> str:
    return (f"the closed loop with {label} diverged at t = {result.diverged_at:.4g} s "
            f"(control period {result.params['control.period']:g} s); the results up to then are written")


def cmd_run(args: argparse.Namespace) -> int:
    params = resolve_params(args)  # before the run modules are imported: a bad parameter answers at once
    from ..runs.outputs import prepare_output_dir
    from ..runs.simulation import Scenario

    Scenario(params, args.duration)  # every parameter checked before the output folder is made
    refuse_existing(args.out, args.force)
    prepare_output_dir(args.out)
    label = str(params["control.controller"])
    result = _run_one(params, args.duration, args.out, label, not args.no_figures, args.quiet)
    m = result.metrics
    print(f"{label}: max |p(w)| = {m.max_abs_p_tip:.3f} m, p(w,end) = {m.final_p_tip:.3f} m, "
          f"RMS p(w) = {m.rms_p_tip:.3f} m, max |tau| = {m.max_abs_tau:.3e} N "
          f"({result.wall_time:.2f} s wall, {m.duration / max(result.wall_time, 1e-9):.0f}x real time)")
    for f in result.faults:
        print(f"fault injected: {f['label']}: {f['samples_applied']} samples")
    print(f"results in {args.out}/ (trace.csv, summary.json, field.npz{', *.png' if not args.no_figures else ''})")
    if result.diverged_at is not None:
        print(f"riser-sim: error: {_divergence_message(result, label)}", file=sys.stderr)
        return EXIT_DIVERGED
    return 0


def metrics_table(rows: dict[str, dict]) -> str:
    """Markdown table of the comparison metrics."""
    head = "| controller | " + " | ".join(h for _, h, _ in METRIC_COLUMNS) + " |"
    sep = "|" + "---|" * (len(METRIC_COLUMNS) + 1)
    lines = [head, sep]
    for label, m in rows.items():
        cells = []
        for key, _, fmt in METRIC_COLUMNS:
            v = m.get(key)
            cells.append("n/a" if v is None else format(v, fmt))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def cmd_compare(args: argparse.Namespace) -> int:
    base = resolve_params(args)  # before the run modules are imported: a bad parameter answers at once
    from ..runs.figures import comparison_figure
    from ..runs.outputs import prepare_output_dir, summary_dict
    from ..runs.simulation import Scenario

    results: dict[str, Result] = {}
    diverged = []
    for label, overrides in COMPARE_RUNS.items():  # every run's parameters checked before the output folder is made
        Scenario(merge(base, overrides, f"compare {label}"), args.duration)
    refuse_existing(args.out, args.force)
    prepare_output_dir(args.out)
    for label, overrides in COMPARE_RUNS.items():
        print(f"[{len(results) + 1}/{len(COMPARE_RUNS)}] {label}", file=sys.stderr, flush=True)
        slug = label.replace(" ", "_").replace("(", "").replace(")", "")
        r = _run_one(merge(base, overrides, f"compare {label}"), args.duration, args.out / slug, label,
                     not args.no_figures, args.quiet)
        results[label] = r
        if r.diverged_at is not None:
            diverged.append(label)
    summaries = {label: summary_dict(r, label) for label, r in results.items()}
    rows = {label: s["metrics"] for label, s in summaries.items()}
    (args.out / "metrics.json").write_text(json.dumps(
        {"duration": args.duration, "runs": {label: {"metrics": s["metrics"], "diverged_at": s["diverged_at"],
                                                     "overrides": COMPARE_RUNS[label]}
                                             for label, s in summaries.items()}}, indent=2) + "\n")
    table = metrics_table(rows)
    (args.out / "metrics.md").write_text(f"# Controllers on the paper scenario ({args.duration:g} s)\n\n{table}")
    if not args.no_figures:
        comparison_figure(results, args.out / "comparison.png")
    print(table)
    print(f"results in {args.out}/ (metrics.md, metrics.json{', comparison.png' if not args.no_figures else ''}, one folder per run)")
    for label in diverged:
        print(f"riser-sim: error: {_divergence_message(results[label], label)}", file=sys.stderr)
    return EXIT_DIVERGED if diverged else 0


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "controllers":
            sys.stdout.write(registry.markdown_table())
            return 0
        if args.command == "params":
            resolved = load_params(args.params, args.set)
            sys.stdout.write(to_template_yaml(resolved) if args.template else to_ros_yaml(resolved))
            return 0
        if args.command == "run":
            return cmd_run(args)
        if args.command == "gains":
            return cmd_gains(args)
        if args.command == "sweep":
            from ..sweep.cli import cmd_sweep

            return cmd_sweep(args)
        return cmd_compare(args)
    except RiserError as exc:
        print(f"riser-sim: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("riser-sim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
