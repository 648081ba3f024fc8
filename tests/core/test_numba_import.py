"""The package imports numba without numba's optional coverage hook (riser_core._cache._import_numba), in a fresh
process as every node and command line starts, and leaves `import coverage` working; with a coverage measurement
of subprocesses (COVERAGE_PROCESS_START) the hook stays on. A process that loads a kernel does not import
scipy.linalg for numba's BLAS check (riser_core._cache._skip_scipy_at_registry_load)."""
from __future__ import annotations

import os
import subprocess
import sys

PROBE = """
import sys
import riser_core.plant.actuator  # a kernel module: imports numba through the stale-cache guard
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
from riser_core.plant.actuator import backlash
tau = backlash(0.0, 5.0, 1.0, 2.0)  # a kernel from the on-disk cache: numba loads its registries here
loaded = "scipy.linalg" in sys.modules
from numba import njit
@njit
def dot(a, b):
    return a @ b
a = np.arange(1.0, 5.0)
print(tau, loaded, dot(a, a) == float(a @ a), "scipy.linalg" in sys.modules)
"""


def test_a_process_that_loads_a_kernel_does_not_import_scipy_linalg_and_a_kernel_can_still_use_blas(tmp_path):
    """riser_core._cache._skip_scipy_at_registry_load: numba's registries load without scipy.linalg (0.29 s of CPU
    in every node), and a kernel with `@` still compiles against scipy's BLAS, which numba then imports."""
    assert probe(tmp_path, code=BLAS_PROBE) == ["3.0", "False", "True", "True"]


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
