"""The controller registry and the names tables: everything derived from them agrees, and stays honest."""
from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import params_with
from riser_core.control import laws
from riser_core.tables import registry
from riser_core.control.controllers import Controller, controller_gains
from riser_core.errors import ConfigError
from riser_core.tables.layouts import CONTROLLER_SIGNALS, GAINS, LOGGED, METRICS, PLANT_SIGNALS, STATE, TIMING, TRACE
from riser_core.runs.simulation import Scenario, run

REPO = Path(__file__).resolve().parents[2]


def test_every_controller_fills_every_gain_of_its_law_from_the_paper_parameters():
    params = params_with()
    for spec in registry.CONTROLLERS:
        g = controller_gains(spec.name, params)
        assert g.shape == (max(1, len(GAINS[spec.law])),)
        assert np.all(np.isfinite(g)), spec.name
        for gain in spec.gains:  # each slot holds the value of its source, not a neighbour's
            if isinstance(gain.source, str) and gain.check != registry.FLAG:
                assert g[GAINS[spec.law][gain.slot]] == float(params[gain.source]), (spec.name, gain.slot)


def test_unknown_controller_name_and_unknown_law_id_are_errors():
    with pytest.raises(ConfigError, match="unknown controller 'pid'; allowed: none, adaptive_inverse, "
                                          "adaptive_inverse_sd, adaptive_inverse_hil, he2011, anti_saturation"):
        Controller("pid", params_with(), 0.001)
    st = np.zeros(len(STATE))
    with pytest.raises(ValueError, match="unknown law id"):
        laws.controller_update(len(registry.LAWS), np.zeros(1), st, 0.0, 0.0, 0.0, 0.001)


@pytest.mark.parametrize("name", [s.name for s in registry.CONTROLLERS if s.law != "none"])
def test_dispatch_runs_the_law_the_spec_names(name):
    """controller_update(kind) gives exactly what the spec's own law function gives (a swapped branch fails)."""
    params = params_with()
    ctrl = Controller(name, params, 0.001)
    law = getattr(laws, "_" + ctrl.spec.law)
    st = ctrl.state.copy()
    signals = [(1.0 + 0.1 * i, 1e-3 * (i - 2), -2e-6 * i) for i in range(5)]
    for y0, y1, y3 in signals:
        expected = law(ctrl.gains, st, y0, y1, y3, 0.001)
        st[STATE["init"]] = 1.0
        assert ctrl.update(y0, y1, y3) == expected
    assert np.array_equal(ctrl.state[STATE["x"]], st[STATE["x"]])


def test_the_trace_and_monitoring_columns_derive_from_the_tables():
    assert TRACE.names[:7] == ("t", "p_tip", "slope", "shear3", "tau", "gamma", "d")
    assert TRACE.names[7:] == LOGGED
    assert set(LOGGED) == {n for law in registry.LAWS for n in law.logs}
    assert PLANT_SIGNALS == ("p_tip", "slope", "shear3", "tau", "d")
    assert CONTROLLER_SIGNALS == ("gamma",) + LOGGED
    r = run(Scenario(params_with("control.controller=adaptive_inverse_sd", "control.period=0.001"), 0.2))
    snap = Controller("adaptive_inverse_sd", params_with(), 0.001).snapshot()
    assert tuple(snap) == CONTROLLER_SIGNALS
    for name in LOGGED:  # each logged column holds its own state slot at the end of the run
        assert r.column(name)[-1] == r.metrics.final_estimates[name], name


def test_contract_lists_and_units_come_from_the_core_tables():
    from riser_msgs_py import contract as c
    from riser_msgs_py import monitoring as mon

    assert mon.PLANT_STATE_FIELDS == PLANT_SIGNALS + ("sample",)
    assert mon.CONTROLLER_STATE_FIELDS == CONTROLLER_SIGNALS + ("max_abs_gamma",)
    assert mon.METRIC_FIELDS == ("t",) + METRICS.names + TIMING.names
    for topic in c.RISER_TOPICS + (c.CLOCK,):
        assert topic in mon.UNITS, topic
    assert mon.UNITS[c.CONTROLLER_STATE]["EI_hat"] == "N m^2" and mon.UNITS[c.PLANT_METRICS]["int_tau2"] == "N^2 s"


def test_cli_help_compare_runs_and_readme_table_come_from_the_registry():
    from riser_core.cli.main import COMPARE_RUNS, build_parser

    assert list(COMPARE_RUNS) == ["none", "adaptive_inverse", "he2011", "anti_saturation",
                                  "anti_saturation (no backlash)"]
    assert COMPARE_RUNS["anti_saturation (no backlash)"] == {"control.controller": "anti_saturation", "backlash.B": 0.0}
    run_parser = build_parser()._subparsers._group_actions[0].choices["run"]
    help_text = run_parser.format_help().replace("\n", " ")
    assert all(spec.name in help_text for spec in registry.CONTROLLERS)
    # the docs' table of controllers is generated from the registry at every build (docs/generate.py)
    spec = importlib.util.spec_from_file_location("docs_generate", REPO / "docs" / "generate.py")
    generate = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(generate)
    assert generate.PAGES["controllers.md"]() == registry.markdown_table()
    assert all(f"| `{c.name}` |" in registry.markdown_table() for c in registry.CONTROLLERS)


def test_a_law_without_every_gain_set_is_refused_by_the_registry_check():
    spec = registry.SPECS["he2011"]
    broken = registry.ControllerSpec("broken", "he2011", "test", gains=spec.gains[:-1])
    registry.SPECS["broken"] = broken
    try:
        with pytest.raises(AssertionError, match="leaves gains \\['D_bar'\\]"):
            controller_gains("broken", params_with())
    finally:
        del registry.SPECS["broken"]


def _metrics_script() -> str:
    return ("import json, numpy as np\n"
            "from riser_core.params import load_params\n"
            "from riser_core.plant.fd_plant import Plant, new_track\n"
            "from riser_core.tables.layouts import METRICS\n"
            "p = Plant.from_params(load_params()); p.track = new_track(1.0, 0.0)\n"
            "p.advance(2.0e5, 500, gamma=3.0e5)\n"
            "print(json.dumps(METRICS.read(p.track)))\n")


def test_editing_a_names_table_recompiles_the_kernels_that_use_it(tmp_path):
    """numba's cache only watches the file that defines a function: without the package-wide stamp
    (riser_core._cache), reordering METRICS in tables/layouts.py would leave plant/fd_kernels.py's cached code
    writing the old slots, and the metrics read by name would come out swapped. Both files sit in sub-folders of
    the package: the stamp must cover every sub-folder, not only the top-level modules."""
    pkg = tmp_path / "riser_core"
    shutil.copytree(REPO / "src" / "riser_core", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    env = dict(os.environ, PYTHONPATH=str(tmp_path))
    env.pop("NUMBA_CACHE_DIR", None)  # numba's in-tree cache of the copy, where the test looks for it

    def metrics() -> dict:
        res = subprocess.run([sys.executable, "-c", _metrics_script()], env=env, capture_output=True, text=True,
                             timeout=300, cwd=tmp_path)
        assert res.returncode == 0, res.stderr
        return json.loads(res.stdout)

    before = metrics()
    assert list((pkg / "plant" / "__pycache__").glob("fd_kernels.plant_advance*.nbi")), \
        "the kernel was not cached in-tree"
    layouts = pkg / "tables" / "layouts.py"
    text = layouts.read_text()
    tau2 = '    Field("int_tau2", "N^2 s", "integral of tau^2 dt"),\n'
    gmax = '    Field("max_abs_gamma", "N", "max |gamma| commanded"),\n'
    assert tau2 in text and gmax in text
    layouts.write_text(text.replace(tau2, "@@").replace(gmax, tau2).replace("@@", gmax))  # swap two slots
    after = metrics()
    assert after == before
    assert before["int_tau2"] == pytest.approx(2.0e5**2 * 500 * 2e-5) and before["max_abs_gamma"] == 3.0e5


BOUNDSCHECK_SCRIPT = """
import json, numpy as np
from riser_core.params import load_params
from riser_core.runs.simulation import Scenario, run
out = {}
for name, period in (("adaptive_inverse", 0.0), ("adaptive_inverse_sd", 0.001), ("he2011", 0.002),
                     ("anti_saturation", 0.001), ("none", 0.0)):
    sc = Scenario(load_params(sets=[f"control.controller={name}", f"control.period={period}",
                                    "current.model=morison", "output.period=0.01"]), 0.3)
    r = run(sc)
    y = sc.plant.boundary()
    sc.controller.update(*y); sc.actuator.update(1.0e6); sc.plant.advance(1.0e6, 7, 1.0e6)
    out[name] = [float(np.sum(r.trace)), float(np.sum(sc.plant.p)), float(np.sum(sc.controller.state))]
print(json.dumps(out))
"""


def test_kernels_stay_in_bounds_and_give_the_same_numbers_interpreted(tmp_path):
    """Numba does not check indices: a layout slot past the end of its vector would read or write memory
    silently. Run every controller, the fused loop and the sample-by-sample kernels as the Python functions
    they are compiled from (NUMBA_DISABLE_JIT=1), where numpy raises IndexError on any index outside an array,
    as NUMBA_BOUNDSCHECK=1 would (negative indices wrap in both), and compare with the compiled build to the
    last bit. Interpreted, the script takes ~4 s of CPU; a bounds-checked compile of the same kernels took ~45."""
    def run_script(**extra) -> dict:
        env = dict(os.environ, **extra)
        res = subprocess.run([sys.executable, "-c", BOUNDSCHECK_SCRIPT], env=env, capture_output=True, text=True,
                             timeout=600)
        assert res.returncode == 0, res.stderr[-3000:]
        return json.loads(res.stdout)

    interpreted = run_script(NUMBA_DISABLE_JIT="1", NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    assert interpreted == run_script()
