"""Compile every numba kernel of the package into its on-disk cache, two groups in parallel.

    python -m riser_core.compile_all [--jobs N]

A fresh install has no compiled kernels: the first process that calls one compiles it (tens of seconds for the
fused loops), and so does every other process that starts before the cache is written, which in a graph of
three nodes, or a test suite of hundreds of processes, is most of them. `make` runs this once after the
install and again only when a source of the package changed (the cache is stamped with a digest of every
module, riser_core._cache), so every later process loads the kernels in a fraction of a second.

First, in this process, the per-sample kernels both paths call (the laws, the estimator, the sensor models and the
sensor faults: ~10 s of compile that each group would otherwise do again). Then the groups, in parallel: the fd
path (the fused loop `runs/loops.simulate_fd` and the plant's per-sample kernels) and the exact path
(`runs/loops.simulate_exact` and its per-sample kernels); each loads the shared kernels from the cache and is
driven once through every controller, as a short run and sample by sample.
"""
from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from typing import Any

# (controller, control period [s], parameter files) that reach every law of the registry through both drivers,
# and the Kalman estimator with the sensor models on (sensors.yaml: its per-sample update and the fused loops'
# estimator path are kernels of their own, which a first run with sensors.yaml would compile)
CASES: tuple[tuple[str, float, tuple[str, ...]], ...] = (
    ("adaptive_inverse", 0.0, ()), ("adaptive_inverse_sd", 0.001, ()), ("he2011", 0.01, ()),
    ("anti_saturation", 0.001, ()), ("none", 0.0, ()), ("adaptive_inverse_hil", 0.01, ()),
    ("adaptive_inverse_hil", 0.01, ("sensors.yaml",)))
GROUPS = ("fd", "exact")


def shared_scenario():
    """The scenario whose objects compile the shared kernels: the Kalman estimator and the sensor models on, so
    that their arrays have the types every case of CASES hands to them (tests/core/test_compile_all.py)."""
    from .params import load_params
    from .runs.simulation import Scenario

    return Scenario(load_params(["sensors.yaml"], sets=["control.controller=adaptive_inverse_hil",
                                                        "control.period=0.01"]), 0.02)


def compile_shared() -> float:
    """Compile the per-sample kernels both groups call (controller_update, the estimator, apply_sensors and the
    sensor faults) into the cache. Returns the seconds it took."""
    t0 = time.monotonic()
    sc = shared_scenario()
    sc.controller.warm_up()
    sc.faults.warm_up()
    sc.sensors.warm_up()
    return time.monotonic() - t0


def case_scenarios(integrator: str) -> Iterator[tuple[str, Any]]:
    """(label, a 0.02 s Scenario) for every case of CASES that runs with `integrator` (fd or exact): what
    compile_group drives, and what tests/core/test_compile_all.py checks the types of."""
    from .params import load_params
    from .runs.simulation import Scenario

    for name, period, files in CASES:
        if integrator == "exact" and period == 0.0:
            continue  # the exact integrator needs a sampled controller
        params = load_params(files, sets=[f"control.controller={name}", f"control.period={period}",
                                          f"grid.integrator={integrator}", "output.period=0.01"])
        yield f"{name} {files}", Scenario(params, 0.02)


def compile_group(integrator: str) -> tuple[str, float]:
    """Run every case of CASES briefly with `integrator` (fd or exact) and warm the per-sample kernels.

    Returns (integrator, seconds)."""
    from .runs.simulation import run

    t0 = time.monotonic()
    for _, sc in case_scenarios(integrator):
        run(sc)
        sc.plant.warm_up()
        sc.controller.warm_up()
        sc.faults.warm_up()
        sc.sensors.warm_up()
    return integrator, time.monotonic() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m riser_core.compile_all", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", type=int, default=2, help="processes compiling at once (default 2: one per group)")
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error(f"--jobs must be at least 1, got {args.jobs}")
    t0 = time.monotonic()
    shared = compile_shared()
    if args.jobs == 1:
        done = [compile_group(g) for g in GROUPS]
    else:
        with ProcessPoolExecutor(max_workers=min(args.jobs, len(GROUPS))) as pool:
            done = list(pool.map(compile_group, GROUPS))
    parts = ", ".join([f"shared {shared:.1f} s"] + [f"{g} {s:.1f} s" for g, s in done])
    print(f"riser_core kernels compiled and cached ({parts}; {time.monotonic() - t0:.1f} s in all)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
