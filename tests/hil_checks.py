"""The check that a lockstep riser-hil run (three processes or composed) reproduces the headless run bit for bit."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from helpers import params_with
from riser_core.outputs import read_trace
from riser_core.simulation import Scenario, run

# riser-hil arguments of the equality runs; assert_reproduces_headless runs the same scenario headless
LOCKSTEP_EQUALITY_ARGS = ("--mode", "lockstep", "--controller", "adaptive_inverse_sd", "--control-period", "0.001",
                          "--duration", "3", "--set", "riser.d_a=2e5")


def assert_reproduces_headless(out: Path) -> None:
    """Every trace column, the field and every metric of the run in `out` equal `riser-sim run` of the same
    scenario (LOCKSTEP_EQUALITY_ARGS), exactly; time compared as ns stamps."""
    hil = read_trace(out / "trace.csv")  # written with %.17g: read back bit for bit
    params = params_with("control.controller=adaptive_inverse_sd", "control.period=0.001", "riser.d_a=2e5")
    headless = run(Scenario(params, 3.0))
    assert len(hil["t"]) == len(headless.trace) == 61
    assert list(hil) == list(headless.columns)
    # time: riser-hil's t is the row's header stamp, exact ns, over 1e9 (hil.assemble: ns / 1e9); the headless t
    # is n dt. Both must name the same ns stamp, one row per 0.05 s output period
    stamps = np.arange(61, dtype=np.int64) * 50_000_000
    assert np.array_equal(hil["t"], stamps / 1e9)
    assert np.array_equal(np.rint(headless.column("t") * 1e9).astype(np.int64), stamps)
    for col in headless.columns[1:]:  # every other column: equal, not close
        assert np.array_equal(hil[col], headless.column(col)), (col, np.max(np.abs(hil[col] - headless.column(col))))
    field = np.load(out / "field.npz")
    assert np.array_equal(field["p"], headless.field)
    assert np.array_equal(field["t"], stamps / 1e9) and np.array_equal(field["s"], headless.s)
    # every metric and every final estimate, exactly (summary.json floats round-trip by repr; NaN is null)
    summary = json.loads((out / "summary.json").read_text())
    expected = {key: None if isinstance(v, float) and np.isnan(v) else v for key, v in headless.metrics.as_dict().items()}
    # the duration is a time too: riser-hil's is the last stamp (3.0), the headless one n dt (3.0000000000000004)
    assert round(summary["metrics"].pop("duration") * 1e9) == round(expected.pop("duration") * 1e9) == stamps[-1]
    assert summary["metrics"] == expected
    assert (out / "vessel_offset.png").exists()
