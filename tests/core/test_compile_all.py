"""`make kernels` (riser_core.compile_all) compiles each fused loop once, and that one compilation serves every
case it drives.

numba compiles a kernel again for every new combination of argument types, and an array's memory layout is part
of its type: one matrix handed over as a non-contiguous view ('A' layout) instead of a C-contiguous array makes
a second specialisation of the whole fused loop, about 20 s of CPU per integrator in the set-up and in every
process that meets that case before the cache holds it.
"""
from __future__ import annotations

import numba
import pytest

from riser_core.compile_all import GROUPS, case_scenarios, shared_scenario
from riser_core.runs.simulation import Scenario


def fused_loop_types(sc: Scenario) -> tuple:
    """numba's types of the object arrays a headless run hands to its fused loop (runs/simulation.run)."""
    return tuple(numba.typeof(a) for a in (sc.plant.arrays, sc.controller.arrays, sc.actuator.arrays,
                                           sc.faults.arrays, sc.sensors.arrays))


@pytest.mark.parametrize("integrator", GROUPS)
def test_every_case_of_the_kernel_compile_shares_one_specialisation_of_the_fused_loop(integrator: str) -> None:
    seen: dict[tuple, str] = {}
    for label, sc in case_scenarios(integrator):
        seen.setdefault(fused_loop_types(sc), label)
    assert len(seen) == 1, (f"{len(seen)} different argument types of the {integrator} fused loop, each a compilation "
                            f"of its own: {list(seen.values())}")


def per_sample_kernel_types(sc) -> tuple:
    """numba's types of what the shared per-sample kernels are called with: the law's gains and state, the
    estimator's arrays, the sensor models' arrays."""
    return tuple(numba.typeof(a) for a in (sc.controller.gains, sc.controller.state, sc.controller.estimator.arrays,
                                           sc.sensors.arrays))


@pytest.mark.parametrize("integrator", GROUPS)
def test_the_shared_kernels_compiled_first_are_the_ones_every_case_calls(integrator: str) -> None:
    """compile_all compiles the laws, the estimator and the sensor models once, on shared_scenario(), before the
    groups; a case that handed them other types would compile them again in both groups."""
    shared = per_sample_kernel_types(shared_scenario())
    for label, sc in case_scenarios(integrator):
        assert per_sample_kernel_types(sc) == shared, label
