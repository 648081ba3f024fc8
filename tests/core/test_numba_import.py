"""The package imports numba without numba's optional coverage hook (riser_core._cache._import_numba), in a fresh
process as every node and command line starts, and leaves `import coverage` working; with a coverage measurement
of subprocesses (COVERAGE_PROCESS_START) the hook stays on. A process that loads a kernel does not import
scipy.linalg for numba's BLAS check (riser_core._cache._skip_scipy_at_registry_load)."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

PROBE = """
import sys
import riser_core.plant.sensors  # a kernel module: imports numba through the stale-cache guard
from numba.misc import coverage_support
hidden = "coverage" not in sys.modules
import coverage
print(hidden, coverage_support.coverage_available, bool(coverage.__version__))
"""


def probe(cwd, code: str = PROBE, **env: str) -> list[str]:
    """The probe's printout; in `cwd` (a measurement started by COVERAGE_PROCESS_START writes its data file there)."""
    clean = {k: v for k, v in os.environ.items() if k != "COVERAGE_PROCESS_START"}
    res = subprocess.run([sys.executable, "-c", code], env={**clean, **env}, capture_output=True, text=True, timeout=120,
                         cwd=cwd)
    assert res.returncode == 0, res.stderr
    return res.stdout.split()


def test_a_process_imports_numba_without_coverage_and_can_still_import_coverage(tmp_path):
    assert probe(tmp_path) == ["True", "False", "True"]


def test_a_coverage_measurement_of_subprocesses_keeps_numbas_hook(tmp_path):
    assert probe(tmp_path, COVERAGE_PROCESS_START=os.devnull) == ["False", "True", "True"]


BLAS_PROBE = """
import sys
import numpy as np
from riser_core.fault_kernels import uniform01
u = uniform01(np.uint64(7), 3, 0, 0)  # a kernel from the on-disk cache: numba loads its registries here
loaded = "scipy.linalg" in sys.modules
from numba import njit
@njit
def dot(a, b):
    return a @ b
a = np.arange(1.0, 5.0)
print(0.0 < u <= 1.0, loaded, dot(a, a) == float(a @ a), "scipy.linalg" in sys.modules)
"""


def test_a_process_that_loads_a_kernel_does_not_import_scipy_linalg_and_a_kernel_can_still_use_blas(tmp_path):
    """riser_core._cache._skip_scipy_at_registry_load: numba's registries load without scipy.linalg (0.29 s of CPU
    in every node), and a kernel with `@` still compiles against scipy's BLAS, which numba then imports."""
    assert probe(tmp_path, code=BLAS_PROBE) == ["True", "False", "True", "True"]


THRUSTER_PROBE = """
import sys
import numpy as np
from riser_core.plant.actuator import Actuator
from riser_core.faults import Faults
act = Actuator(1.0, 2.0, tau_max=10.0, rate_max=1e3, time_constant=0.05, period=0.01)
faults = Faults([{"target": "thruster", "type": "loss", "start": 0.0, "end": None, "fraction": 0.5}], 0.01)
taus = [faults.thruster(k, act.update(g)) for k, g in enumerate((5.0, 20.0, -20.0))]
print("numba" in sys.modules, "llvmlite" in sys.modules, *taus)
"""


def test_the_thruster_side_runs_as_plain_python_without_numba_and_the_compiled_loop_compiles_the_same_functions(tmp_path):
    """riser_core.jitable: the actuator and the thruster faults, used from Python as a thruster process uses them,
    never import numba; their values are those of (4) and the lag written out here, halved by the loss. The same
    functions compiled into a kernel give the same numbers bit for bit."""
    import math

    out = probe(tmp_path, code=THRUSTER_PROBE)
    assert out[:2] == ["False", "False"], out
    a = math.exp(-0.01 / 0.05)
    # the play (4): clamp(prev, gamma - 2, gamma + 2); then |u| <= 10; then |u - prev| <= 1e3 N/s x 0.01 s:
    # 5 -> 3; 20 -> 18 -> 10; -20 -> -18 -> -10 -> 0 (10 at most 10 N down)
    u, tau = [3.0, 10.0, 0.0], []
    prev_tau = 0.0
    for x in u:
        prev_tau = a * prev_tau + (1.0 - a) * x
        tau.append(0.5 * prev_tau)
    assert [float(v) for v in out[2:]] == pytest.approx(tau, rel=1e-15)

    from riser_core import _cache  # noqa: F401  (as every kernel module: numba, then the jitable registrations)
    from numba import njit

    from riser_core.plant.actuator import Actuator, actuator_update

    @njit
    def run(params, state, gammas, period):
        return [actuator_update(params, state, g, period) for g in gammas]

    rng = np.random.default_rng(3)
    gammas = rng.normal(0.0, 8.0, 500)
    py, nb = Actuator(1.0, 2.0, 10.0, 1e3, 0.05, 0.01), Actuator(1.0, 2.0, 10.0, 1e3, 0.05, 0.01)
    assert [py.update(g) for g in gammas] == run(nb.params, nb.state, gammas, nb.period)


def test_no_kernel_of_the_package_calls_np_convolve_or_np_correlate():
    """The only calls whose compilation numba decides by its BLAS check, which the package's processes skip."""
    import ast
    from pathlib import Path

    import riser_core

    found = []
    for path in Path(riser_core.__file__).parent.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef) and any("jit" in ast.unparse(d) for d in node.decorator_list):
                calls = {ast.unparse(c.func) for c in ast.walk(node) if isinstance(c, ast.Call)}
                found += [f"{path.name}:{node.name}: {c}" for c in calls if c.split(".")[-1] in ("convolve", "correlate")]
    assert not found, found
