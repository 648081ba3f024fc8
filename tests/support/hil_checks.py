"""The check that a lockstep riser-hil run (three processes or composed) reproduces the headless run bit for bit."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from host_cpu import steal_share
from riser_core.control import checkpoint
from riser_core.errors import ConfigError
from riser_core.runs.outputs import read_trace
from riser_core.params import load_params
from riser_core.runs.simulation import Scenario, run

# the equality scenarios: id -> (riser-hil arguments, parameter files, --set items of the same scenario headless)
EQUALITY_CASES = {
    "adaptive_inverse_sd-1ms": (("--controller", "adaptive_inverse_sd", "--control-period", "0.001"), (),
                                ("control.controller=adaptive_inverse_sd", "control.period=0.001")),
    # the HIL scenario: adaptive_inverse_hil at 10 ms with the thruster limits (the installed file, by name)
    "thruster.yaml-10ms": (("--params", "thruster.yaml", "--control-period", "0.01"), ("thruster.yaml",), ()),
}
COMMON_ARGS = ("--mode", "lockstep", "--duration", "3", "--set", "riser.d_a=2e5")
LOCKSTEP_EQUALITY_ARGS = COMMON_ARGS + EQUALITY_CASES["adaptive_inverse_sd-1ms"][0]


def assert_reproduces_headless(out: Path, case: str = "adaptive_inverse_sd-1ms", extra_sets: tuple = (),
                               figures: bool = True) -> None:
    """Every trace column, the field and every metric of the run in `out` equal `riser-sim run` of the same
    scenario (EQUALITY_CASES[case] with COMMON_ARGS, plus `extra_sets`), exactly; time compared as ns stamps."""
    _, files, sets = EQUALITY_CASES[case]
    hil = read_trace(out / "trace.csv")  # written with %.17g: read back bit for bit
    params = load_params(list(files), [*sets, "riser.d_a=2e5", *extra_sets])
    headless = run(Scenario(params, 3.0))
    assert float(np.max(np.abs(headless.column("tau")))) > 0.0  # the thruster did act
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
    assert (out / "vessel_offset.png").exists() == figures  # figures unless --no-figures


def checkpoint_stamp(path: Path) -> int:
    """The stamp [ns] of the controller checkpoint at `path` (riser_core.control.checkpoint.read), or -1 while
    there is none (the file is replaced atomically, so a file that is there is whole)."""
    try:
        return checkpoint.read(path).stamp_ns
    except ConfigError:
        return -1


MACHINE_ROUND_TRIP_SHARE = 0.25  # a realtime verdict needs the round trip's median within a quarter of the period
MACHINE_STEAL_SHARE = 0.10  # ... unless the host left this VM its cores (steal at most a tenth of its CPU time)


def skip_unless_the_machine_keeps_time(summary: dict, period: float, what: str, since: tuple[int, int]) -> None:
    """Skip a realtime verdict the machine could not give: when the host took more than a tenth of this VM's
    CPU time during the run (steal, from `since` = host_cpu.cpu_times() before it) and the graph's round trip (the
    plant's latency p50: state out, thrust back) took more than a quarter of the sample period. Both: a slow
    round trip alone is also what a mispaced plant gives (ten times ahead, its samples queue), and that must
    still fail. On the 2-core VM the p50 is ~0.7 ms at 10 ms and steal 0-5 % when the host leaves it the
    cores; seen 7.7-32.6 ms with 50 % steal (every other sample late, with the tree before and after a change
    alike). The skip says what was measured."""
    import pytest

    share = steal_share(since)  # nan if no CPU time passed: no skip
    p50 = float(summary["hil"]["plant"]["latency_p50"])
    if share > MACHINE_STEAL_SHARE and p50 > MACHINE_ROUND_TRIP_SHARE * period:
        pytest.skip(f"{what}: the host took {100 * share:.0f} % of this machine's CPU time during the run and the "
                    f"round trip p50 was {p50 * 1e3:.1f} ms, more than {MACHINE_ROUND_TRIP_SHARE:g} of the "
                    f"{period * 1e3:g} ms period (a machine that keeps time: ~0.7 ms): the verdict would be the "
                    "machine's")
