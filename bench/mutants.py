"""`make mutants`: plant a curated set of bugs, one at a time, and report which the fast tests catch.

Each mutant is a documented one-line change of the real code (sign flips, dropped terms, swapped indices,
off-by-one in the backward differences and in the stencil, wrong ghost points, wrong units in a message).
For each, the repository is copied to a temporary folder, the change is applied there (never in the working
tree), and the fast tests that need no ROS graph run against the copy (`pytest -x`: the first failure is
enough). A mutant is *caught* when the tests fail. The kernels recompile in each copy (its own numba cache).

    python bench/mutants.py [--jobs N] [--only NAME ...] [--list]

Prints one row per mutant (caught or MISSED, which test caught it, seconds) and a markdown table; exits 1 if
any mutant is missed. numba is not mutmut-friendly (its cache is keyed by file), hence this small runner.
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
COPY = ("src", "riser_msgs_py", "riser_plant", "riser_controller", "tests", "bags", "pyproject.toml", "README.md")
FAST_TESTS = ("tests/test_laws.py", "tests/test_backlash.py", "tests/test_controllers.py", "tests/test_drivers.py",
              "tests/test_fd_validation.py", "tests/test_energy.py", "tests/test_loads.py", "tests/test_convert.py",
              "tests/test_metrics.py", "tests/test_thruster.py", "tests/test_hil_controller.py",
              "tests/test_registry.py", "tests/test_sweep.py")  # test_sweep last: ~1 min of real Dask processes
SLOW = "not boundscheck and not recompiles"  # the two subprocess-compiling registry tests


@dataclass(frozen=True)
class Mutant:
    name: str
    area: str  # laws | actuator | stencil | loads | metrics | message | sweep
    file: str
    old: str
    new: str
    what: str


K, L, A, P = "src/riser_core/kernels.py", "src/riser_core/laws.py", "src/riser_core/actuator.py", "src/riser_core/plant.py"
CV = "riser_msgs_py/riser_msgs_py/convert.py"
SW = "src/riser_core/sweep.py"
MUTANTS = (
    # ---- controller laws ----
    Mutant("beta_dropped_14", "laws", L, "lam * beta * alpha  # (14)", "lam * alpha  # (14)",
           "(14) without beta: gamma = tau_d/varrho + lambda_hat alpha"),
    Mutant("x_sign_16", "laws", L, "x = v0 - k2 * y3 + k3 * y1  # (16)", "x = v0 + k2 * y3 + k3 * y1  # (16)",
           "(16) sign of the kappa2 p''' term flipped"),
    Mutant("m_hat_dropped_15", "laws", L, "+ st[S_M_HAT] * (k2 * v3 - k3 * v1) - th * st[S_D_HAT])  # (15)",
           "- th * st[S_D_HAT])  # (15)", "(15) without the m_hat term"),
    Mutant("alpha_leak_sign_17", "laws", L, "- beta / bm * abs(dtau) * st[S_ALPHA]  # (17)",
           "+ beta / bm * abs(dtau) * st[S_ALPHA]  # (17)", "(17) sign of the alpha leakage flipped"),
    Mutant("lambda_leak_dropped_18", "laws", L, "* beta * x * alpha - lam)  # (18)", "* beta * x * alpha)  # (18)",
           "(18) without the -lambda_hat term"),
    Mutant("T_hat_sign_20", "laws", L, "st[S_T_HAT] += Tc * (-x * y1 - g[G_VS2]", "st[S_T_HAT] += Tc * (x * y1 - g[G_VS2]",
           "(20) sign of the regressor flipped"),
    Mutant("EI_hat_gain_index_21", "laws", L, "(x * y3 - g[G_VS3] * st[S_EI_HAT])", "(x * y3 - g[G_VS2] * st[S_EI_HAT])",
           "(21) reads varsigma2 instead of varsigma3 (swapped gain index)"),
    Mutant("lambda_projection_lower", "laws", L, "lam = min(max(lam, 0.0), g[G_LAMBDA_MAX])", "lam = min(lam, g[G_LAMBDA_MAX])",
           "adaptive_inverse_sd: projection of lambda_hat loses its lower bound 0"),
    Mutant("difference_wrong_history", "laws", L, "v1 = (y1 - st[S_Y1]) / Tc", "v1 = (y1 - st[S_Y0]) / Tc",
           "backward difference of p'(w) against the previous p(w) (swapped index)"),
    Mutant("difference_history_not_kept", "laws", L, "    st[S_Y0], st[S_Y1], st[S_Y3] = y0, y1, y3\n    st[S_V0]",
           "    st[S_V0]", "backward differences never move their history on (off by one: always from sample 0)"),
    Mutant("he2011_ua_sign", "laws", L, "ua = v0 - k1 * y3 + k2 * y1\n    sgn = 0.0", "ua = v0 - k1 * y3 - k2 * y1\n    sgn = 0.0",
           "he2011: sign of k2 p'(w) in u_a flipped"),
    Mutant("he2011_disturbance_sign", "laws", L, "- g[H_DBAR] * sgn", "+ g[H_DBAR] * sgn",
           "he2011: the disturbance-bound term pushes the wrong way"),
    Mutant("anti_sat_lower_limit", "laws", L, "u = min(max(u0, g[A_TMIN]), g[A_TMAX])", "u = min(u0, g[A_TMAX])",
           "anti_saturation: the lower command limit dropped"),
    Mutant("anti_sat_windup_sign", "laws", L, "+ g[A_K4] * dtau / g[A_K5])", "- g[A_K4] * dtau / g[A_K5])",
           "anti_saturation: anti-windup sign flipped"),
    Mutant("hil_side_flipped", "laws", L, "            side, ext = -1.0, u_d\n", "            side, ext = 1.0, u_d\n",
           "adaptive_inverse_hil: the inverse never switches to the lower side of the play"),
    Mutant("hil_alpha_euler", "laws", L, "* math.exp(-abs(u_d - u_prev) / A)  # (17)", "* (1.0 - abs(u_d - u_prev) / A)  # (17)",
           "adaptive_inverse_hil: (17) by explicit Euler over the travel instead of exactly"),
    Mutant("hil_beta_dropped_14", "laws", L, "gamma = u_d / g[I_VARRHO] + st[S_LAMBDA] * g[I_BETA] * alpha  # (14)",
           "gamma = u_d / g[I_VARRHO] + st[S_LAMBDA] * alpha  # (14)", "adaptive_inverse_hil: (14) without beta"),
    Mutant("hil_T_hat_unprojected", "laws", L, "0.0, g[I_TMAX])  # (20)", "-1e30, 1e30)  # (20)",
           "adaptive_inverse_hil: T_hat no longer projected onto [0, T_max]"),
    # ---- actuator ----
    Mutant("backlash_lower_edge", "actuator", A, "lower = varrho * (gamma - B)", "lower = varrho * (gamma + B)",
           "backlash (4): lower edge on the wrong side (no play)"),
    Mutant("backlash_memory", "actuator", A, "act_state[X_PLAY] = tau  #", "act_state[X_PLAY] = gamma  #",
           "backlash: the play remembers the command instead of its output"),
    Mutant("thrust_limit_lower", "actuator", A, "        if tau < -tmax:\n            tau = -tmax",
           "        if tau < -tmax:\n            tau = tmax", "thrust limit: the lower clamp sets the upper value"),
    Mutant("rate_limit_step", "actuator", A, "step = act[U_RMAX] * Tc", "step = 1.5 * act[U_RMAX] * Tc",
           "rate limit lets 1.5 x rate_max through"),
    Mutant("thruster_windup", "actuator", A, "act_state[X_PLAY] = tau  # no windup", "act_state[X_PLAY] = backlash(prev, gamma, "
           "act[U_VARRHO], act[U_B])  # no windup", "the play remembers the unlimited thrust (windup)"),
    Mutant("lag_euler", "actuator", A, "a = math.exp(-Tc / act[U_TLAG])", "a = 1.0 - Tc / act[U_TLAG]",
           "first-order lag discretised by Euler instead of exactly"),
    Mutant("reset_keeps_play", "actuator", A, "        self.state[:] = 0.0", "        pass",
           "Actuator.reset() leaves the play where it was"),
    # ---- FD stencil and plant ----
    Mutant("stencil_interior_6", "stencil", K, "(pm2 - 4.0 * pm1 + 6.0 * p0 - 4.0 * p1 + p2)",
           "(pm2 - 4.0 * pm1 + 5.0 * p0 - 4.0 * p1 + p2)", "interior bending stencil 1 -4 5 -4 1"),
    Mutant("ghost_bottom", "stencil", K, "-bend * (7.0 * pm2 - 4.0 * pm1 + p0)", "-bend * (6.0 * pm2 - 4.0 * pm1 + p0)",
           "ghost point p_-1 = p_1 (p'(0) = 0) applied wrong at node 1"),
    Mutant("ghost_top", "stencil", K, "+ 5.0 * p[N - 1] - 2.0 * p[N])", "+ 4.0 * p[N - 1] - 2.0 * p[N])",
           "ghost point p_N+1 = 2 p_N - p_N-1 (p''(w) = 0) applied wrong at node N-1"),
    Mutant("vessel_tension_sign", "stencil", K, "- coef[C_T_DX] * (p[N] - p[N - 1])", "+ coef[C_T_DX] * (p[N] - p[N - 1])",
           "vessel equation (3): sign of T p'(w) flipped"),
    Mutant("sensor_third_derivative_sign", "stencil", K, "third = -(p[N - 2] - 2.0 * p[N - 1] + p[N])",
           "third = (p[N - 2] - 2.0 * p[N - 1] + p[N])", "p'''(w) reported with the wrong sign"),
    Mutant("damping_dropped", "stencil", P, '(1.0 - g) / (1.0 + g), dt * dt / (1.0 + g)', '1.0, dt * dt / (1.0 + g)',
           "central step without the damping factor (1 - g)/(1 + g)"),
    Mutant("taylor_start", "stencil", P, "1.0 - g, 0.5 * dt * dt", "1.0 - g, dt * dt",
           "Taylor start p^1 = p^0 + dt v0 + dt^2 a (instead of dt^2/2 a)"),
    # ---- loads and metrics ----
    Mutant("disturbance_cosine", "loads", K, "table[i] += a * s", "table[i] += a * c",
           "d(t) tabulated with cos instead of sin"),
    Mutant("rms_abs", "metrics", K, "rms_sum += p[N] * p[N] * dt", "rms_sum += abs(p[N]) * dt",
           "RMS accumulates abs(p) instead of p^2"),
    Mutant("band_twice", "metrics", K, "if tip > band:", "if tip > 2.0 * band:", "settle time uses twice the band"),
    # ---- messages ----
    Mutant("shear_force_unit", "message", CV, "msg.vector.y = float(EI * shear3)", "msg.vector.y = float(shear3)",
           "/riser/sensors/shear vector.y in 1/m^2 instead of N (EI p''')"),
    Mutant("stamp_microseconds", "message", CV, "return Time(sec=int(ns // NS_PER_S), nanosec=int(ns % NS_PER_S))",
           "return Time(sec=int(ns // NS_PER_S), nanosec=int(ns % NS_PER_S) // 1000)",
           "stamps written in microseconds in the nanosec field"),
    # ---- robustness sweeps (riser-sim sweep) ----
    Mutant("sweep_mismatch_lost", "sweep", SW, "sc.controller = Controller(str(cp[\"control.controller\"]), cp, sc.control_period)",
           "sc.controller = Controller(str(cp[\"control.controller\"]), sc.params, sc.control_period)",
           "mismatch: the controller is built from the plant's true parameters instead of the ones it assumes"),
    Mutant("sweep_resume_forgets", "sweep", SW, "self.done = {r[\"case_id\"] for r in rows}", "self.done = set()",
           "resume: the finished rows are not counted as done, so a re-run computes and appends them again"),
    Mutant("sweep_no_resubmit", "sweep", SW, "if n > RESUBMIT:", "if n > 0:",
           "a case the scheduler gave up on (its worker was killed) is dropped instead of resubmitted"),
)


def original_text(root: Path, m: Mutant) -> str:
    """The file the mutant changes, checked to hold its original text exactly once."""
    text = (root / m.file).read_text()
    count = text.count(m.old)
    if count != 1:
        raise SystemExit(f"mutant {m.name}: the original text occurs {count} times in {m.file} (must be once): "
                         f"update bench/mutants.py")
    return text


def apply(root: Path, m: Mutant) -> None:
    (root / m.file).write_text(original_text(root, m).replace(m.old, m.new))


def run_tests(root: Path) -> tuple[bool, str, float]:
    """(tests failed, the first failing test or '', seconds) for the tree at `root`."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(str(root / p) for p in ("src", "riser_msgs_py", "riser_plant",
                                                                                "riser_controller")))
    env.pop("NUMBA_CACHE_DIR", None)
    env["RISER_PLANTED_BUGS"] = "1"  # hypothesis tests report the first failing example without shrinking it
    tests = [t for t in FAST_TESTS if (root / t).exists()]
    t0 = time.monotonic()
    res = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-k", SLOW, *tests],
                         cwd=root, env=env, capture_output=True, text=True, timeout=1800)
    failed = re.findall(r"^FAILED (\S+)", res.stdout, re.M) or re.findall(r"^ERROR (\S+)", res.stdout, re.M)
    return res.returncode != 0, (failed[0] if failed else ""), time.monotonic() - t0


def trial(m: Mutant | None) -> tuple[Mutant | None, bool, str, float]:
    with tempfile.TemporaryDirectory(prefix="riser-mutant-") as tmp:
        root = Path(tmp)
        for name in COPY:
            src = REPO / name
            if src.is_dir():
                shutil.copytree(src, root / name, symlinks=True,
                                ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", ".pytest_cache"))
            else:
                shutil.copy2(src, root / name)
        if m is not None:
            apply(root, m)
        failed, first, secs = run_tests(root)
        return m, failed, first, secs


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2, help="mutants tested at once (default 2)")
    ap.add_argument("--only", nargs="+", default=[], metavar="NAME")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    args = ap.parse_args()
    chosen = [m for m in MUTANTS if not args.only or m.name in args.only]
    if args.list:
        for m in chosen:
            print(f"{m.name:32s} {m.area:9s} {m.what}")
        return 0
    for m in chosen:  # every original text must still be there, before spending minutes on runs
        original_text(REPO, m)
    _, failed, first, secs = trial(None)
    if failed:
        print(f"the unmutated tree fails its fast tests ({first}); fix that first", file=sys.stderr)
        return 2
    print(f"baseline: fast tests pass in {secs:.0f} s; {len(chosen)} mutants, {args.jobs} at a time", flush=True)
    rows = []
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        for m, failed, first, secs in pool.map(trial, chosen):
            assert m is not None
            rows.append((m, failed, first, secs))
            print(f"{'caught' if failed else 'MISSED':7s} {m.name:32s} {secs:6.0f} s  {first}", flush=True)
    missed = [m for m, failed, _, _ in rows if not failed]
    print("\n| mutant | area | planted bug | caught by | s |\n| --- | --- | --- | --- | --- |")
    for m, failed, first, secs in rows:
        print(f"| `{m.name}` | {m.area} | {m.what} | {('`' + first.split('::')[-1] + '`') if failed else '**missed**'} "
              f"| {secs:.0f} |")
    print(f"\n{len(rows) - len(missed)} of {len(rows)} planted bugs caught")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
