"""The package imports numba without numba's optional coverage hook (riser_core._cache._import_numba), in a fresh
process as every node and command line starts, and leaves `import coverage` working; with a coverage measurement
of subprocesses (COVERAGE_PROCESS_START) the hook stays on."""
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


def probe(cwd, **env: str) -> list[str]:
    """The probe's printout; in `cwd` (a measurement started by COVERAGE_PROCESS_START writes its data file there)."""
    clean = {k: v for k, v in os.environ.items() if k != "COVERAGE_PROCESS_START"}
    res = subprocess.run([sys.executable, "-c", PROBE], env={**clean, **env}, capture_output=True, text=True, timeout=120,
                         cwd=cwd)
    assert res.returncode == 0, res.stderr
    return res.stdout.split()


def test_a_process_imports_numba_without_coverage_and_can_still_import_coverage(tmp_path):
    assert probe(tmp_path) == ["True", "False", "True"]


def test_a_coverage_measurement_of_subprocesses_keeps_numbas_hook(tmp_path):
    assert probe(tmp_path, COVERAGE_PROCESS_START=os.devnull) == ["False", "True", "True"]
