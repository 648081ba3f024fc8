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
COPY = ("src", "riser_msgs_py", "riser_plant", "riser_controller", "tests", "bags", "docs", "pyproject.toml", "README.md")
FAST_TESTS = ("tests/core/test_laws.py", "tests/core/test_backlash.py", "tests/core/test_controllers.py", "tests/core/test_drivers.py",
              "tests/core/test_fd_validation.py", "tests/core/test_energy.py", "tests/core/test_loads.py", "tests/graph/test_convert.py",
              "tests/core/test_metrics.py", "tests/core/test_thruster.py", "tests/core/test_hil_controller.py",
              "tests/graph/test_registry.py", "tests/core/test_gains.py", "tests/core/test_faults.py",
              "tests/core/test_guards.py", "tests/graph/test_checkpoint.py", "tests/graph/test_diagnostics.py",
              "tests/core/test_exact.py",
              "tests/core/test_sweep.py")  # test_sweep last: ~1 min of real Dask processes
SLOW = "not recompiles"  # the registry test that compiles a copy of the package in a subprocess
SKIPPED = "SKIPPED"  # every test of the mutant skipped here (neither caught nor missed)


@dataclass(frozen=True)
class Mutant:
    name: str
    area: str  # laws | actuator | stencil | loads | metrics | design | message | faults | guard | seam | restart | diag
    #            | multihost | exact | sweep | estimator | sensors | pacing
    file: str
    old: str
    new: str
    what: str
    tests: tuple[str, ...] = ()  # the tests that must catch it when not the fast ones (e.g. the seam suite, ROS)


G, ARB = "src/riser_core/control/guards.py", "riser_plant/riser_plant/drivers/intruders.py"
AUTH = "riser_msgs_py/riser_msgs_py/command_auth.py"
K, L = "src/riser_core/plant/fd_kernels.py", "src/riser_core/control/laws.py"
A, P = "src/riser_core/plant/actuator.py", "src/riser_core/plant/fd_plant.py"
DS = "src/riser_core/design.py"
CV = "riser_msgs_py/riser_msgs_py/convert.py"
MT, SEAM_PY = "riser_plant/riser_plant/drivers/modbus/thruster.py", "riser_plant/riser_plant/drivers/seam.py"
SEAM = "tests/conformance/test_seam.py::"
PLANT_NODE = "riser_plant/riser_plant/plant_node.py"
RT_PACING = "tests/graph/test_ros_graph.py::test_realtime_closes_its_samples_on_time_at_rtf_1"
STALLED_RECORDER = "tests/graph/test_record_topics.py::test_a_recorder_stopped_while_900_clocks_go_out_still_records_every_one"
F, FK = "src/riser_core/faults.py", "src/riser_core/fault_kernels.py"
CK, DG = "src/riser_core/control/checkpoint.py", "riser_msgs_py/riser_msgs_py/diagnostics.py"
SUPERVISOR = "riser_plant/riser_plant/bringup/supervisor.py"
REC = "riser_plant/riser_plant/bagtools/recorder_node.py"
MULTIHOST = ("tests/graph/test_multihost.py",)  # needs root (network namespaces); run under `ip netns exec`
EX = "src/riser_core/plant/exact.py"
SW = "src/riser_core/sweep/run.py"
ES, SE = "src/riser_core/control/estimator.py", "src/riser_core/plant/sensors.py"
EST_TESTS, SEN_TESTS = ("tests/core/test_estimator.py",), ("tests/core/test_sensors.py",)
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
    Mutant("hil_side_flipped", "laws", L, "            return -1.0, u\n", "            return 1.0, u\n",
           "adaptive_inverse_hil: the inverse never switches to the lower side of the play"),
    Mutant("hil_hysteresis_upper_side", "laws", L, "        if u < ext - h:\n", "        if u < ext + h:\n",
           "adaptive_inverse_hil: the dead band of the upper side moved to the other side of the maximum "
           "(turns down at once)"),
    Mutant("hil_hysteresis_lower_side", "laws", L, "    if u > ext + h:\n", "    if u > ext - h:\n",
           "adaptive_inverse_hil: the dead band of the lower side moved to the other side of the minimum "
           "(turns up at once)"),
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
    Mutant("max_abs_past_the_end", "metrics", K, "for i in range(p.shape[0]):\n        a = abs(p[i])",
           "for i in range(p.shape[0] + 1):\n        a = abs(p[i])",
           "max |p| reads one node past the end of the profile (compiled: whatever memory follows it)"),
    # ---- design conditions (riser-sim gains) ----
    Mutant("design_44_without_EI", "design", DS, "a44 - (q if as_printed else EI * q) / (2.0 * k.nu5),  # (44)",
           "a44 - q / (2.0 * k.nu5),  # (44)", "(44) evaluated as printed (without EI) by default"),
    Mutant("design_bound_without_iota", "design", DS, "denom = xi * plant.T * iota1 * (1.0 if as_printed else iota)",
           "denom = xi * plant.T * iota1", "(54) without iota under the root (the printed typo) by default"),
    Mutant("design_omega1_sign", "design", DS, "+ psi * rho / 2.0  # (45)", "- psi * rho / 2.0  # (45)",
           "(45): sign of psi rho/2 in omega1 flipped"),
    # ---- fault injection ----
    Mutant("fault_bias_sign", "faults", FK, "w[tgt] = w[tgt] + par\n", "w[tgt] = w[tgt] - par\n",
           "sensor bias fault applied with the wrong sign"),
    Mutant("fault_delay_off_by_one", "faults", FK, "hist[tgt, max(k - int(par), 0) % L]",
           "hist[tgt, max(k - int(par) + 1, 0) % L]", "sensor delay fault one sample short (n - 1 samples)"),
    Mutant("fault_noise_counter", "faults", FK, "par * gaussian(seed, k, i)", "par * gaussian(seed, fa.applied[i], i)",
           "noise drawn by the count of draws instead of the sample index (not reproducible from the sample)"),
    Mutant("fault_loss_fraction", "faults", F, "tau = tau * (1.0 - tab[i, F_PARAM])", "tau = tau * tab[i, F_PARAM]",
           "thruster loss delivers the lost fraction instead of what remains"),
    # ---- the exact sampled-data integrator (grid.integrator=exact) ----
    Mutant("exact_gamma_first_term", "exact", EX, "T, gam = F[:n, :n], F[:n, n].copy()",
           "T, gam = F[:n, :n], h * mo.WB", "Gamma = Tc B, the first term of its series, instead of int expm(A s) ds B"),
    Mutant("exact_periodic_phase", "exact", EX, "xp[1 + 2 * j], xp[2 + 2 * j] = -Z.imag, Z.real",
           "xp[1 + 2 * j], xp[2 + 2 * j] = Z.imag, Z.real", "exosystem: the periodic response to d(t) with the wrong phase"),
    Mutant("exact_exosystem_late", "exact", EX, "_set_time(ea, (n0 + nsteps) * dt)", "_set_time(ea, n0 * dt)",
           "exosystem evaluated one control period late (the sensors see x_p of the previous sample)"),
    Mutant("exact_current_mean", "exact", EX, "c = c + (1.0 + 0.5 * a * a) * F", "c = c + (1.0 + a * a) * F",
           "current u^2 expanded with mean 1 + a^2 instead of 1 + a^2/2"),
    # ---- messages ----
    Mutant("shear_force_unit", "message", CV, "msg.vector.y = float(EI * shear3)", "msg.vector.y = float(shear3)",
           "/riser/sensors/shear vector.y in 1/m^2 instead of N (EI p''')"),
    Mutant("stamp_microseconds", "message", CV, "return Time(sec=int(ns // NS_PER_S), nanosec=int(ns % NS_PER_S))",
           "return Time(sec=int(ns // NS_PER_S), nanosec=int(ns % NS_PER_S) // 1000)",
           "stamps written in microseconds in the nanosec field"),
    # ---- the actuator seam: caught by the conformance suite (real processes, ROS) ----
    Mutant("modbus_thrust_echoes_command", "seam", MT, "        return fb.tau\n", "        return setpoint\n",
           "modbus_thruster reports the set-point it wrote instead of the drive's delivered-thrust feedback",
           (SEAM + "test_the_thrust_reported_is_the_thrust_delivered_not_the_command[modbus_thruster]",)),
    Mutant("modbus_heartbeat_not_advanced", "seam", MT, "self.heartbeat = (self.heartbeat + 1) & 0xFFFF",
           "self.heartbeat = self.heartbeat & 0xFFFF", "modbus_thruster never advances the drive's heartbeat",
           (SEAM + "test_the_thrust_reported_is_the_thrust_delivered_not_the_command[modbus_thruster]",)),
    Mutant("modbus_blocks_executor", "seam", MT, "self.heartbeat, control, budget)",
           "self.heartbeat, control, self.settings.link.io_timeout)",
           "modbus_thruster waits for the drive as long as a request may take (io_timeout), not its io_budget",
           ("tests/graph/test_modbus.py::test_no_drive_fails_configure_and_a_frozen_drive_never_blocks_the_executor",)),
    Mutant("seam_nan_applied", "seam", SEAM_PY, "        if not math.isfinite(gamma):", "        if False:",
           "a NaN/inf command goes through to the thruster instead of being refused",
           (SEAM + "test_nan_and_inf_commands_are_refused_counted_and_answered_with_the_thrust_in_force[backlash_actuator]",)),
    Mutant("seam_resent_reapplied", "seam", SEAM_PY, "        if ns > self._last_stamp:", "        if ns >= self._last_stamp:",
           "a re-sent command (same stamp) is applied again",
           (SEAM + "test_a_resent_stamp_is_answered_without_being_applied_twice[backlash_actuator]",)),
    Mutant("seam_watchdog_zero_behind_command", "seam", SEAM_PY,
           "max(self.get_clock().now().nanoseconds, self._last_stamp + 1)", "self.get_clock().now().nanoseconds",
           "the watchdog's zero stamped by a clock behind the newest command: a plant ordering by stamp ignores it",
           (SEAM + "test_the_watchdog_zero_is_stamped_after_the_newest_command_even_with_the_clock_behind_it"
            "[backlash_actuator]",)),
    # ---- input guard and command arbitration ----
    Mutant("guard_counts_own_stall_as_silence", "guard", G, "        return now - self.asleep\n", "        return now\n",
           "a stall of the controller process itself is taken for a silence of its sensors"),
    Mutant("guard_passes_nan", "guard", G, "if not (math.isfinite(y0) and math.isfinite(y1) and math.isfinite(y3)):",
           "if not math.isfinite(y0):", "input guard checks only p(w): a NaN slope or shear reaches the law"),
    Mutant("gap_not_bridged", "guard", G, "state[slot] = y - (y - state[slot]) / gap", "state[slot] = state[slot]",
           "first difference after a gap spans it as one period (no bridge)"),
    Mutant("intruder_not_reported", "seam", ARB, "            if foreign:\n", "            if False:\n",
           "a publisher of /riser/command other than the command source is not reported on /diagnostics",
           ("tests/graph/test_arbitration.py::test_a_rogue_publisher_never_moves_the_thruster_in_a_realtime_graph",)),
    # ---- command authentication: caught by the conformance suite (real processes, ROS) ----
    Mutant("auth_tag_not_checked", "seam", AUTH, "        if not hmac.compare_digest(tag, self._mac.tag(_content(msg, link, fresh, name))):",
           "        if False:", "a signed command is accepted whatever its tag (wrong key, flipped bit)",
           (SEAM + "test_unsigned_forged_and_replayed_commands_are_not_applied_not_answered_and_counted[backlash_actuator]",)),
    Mutant("auth_freshness_not_checked", "seam", AUTH,
           "        if fresh <= self._floor or fresh <= self._newest.get(link, 0):", "        if False:",
           "a replayed command (freshness value not newer) is accepted",
           (SEAM + "test_unsigned_forged_and_replayed_commands_are_not_applied_not_answered_and_counted[backlash_actuator]",)),
    Mutant("auth_history_after_activation", "seam", AUTH, "        if fresh <= self._floor or", "        if",
           "a (re)activated driver accepts commands signed before its activation",
           (SEAM + "test_a_command_signed_before_the_drivers_activation_is_not_applied[backlash_actuator]",)),
    # ---- diagnostics and checkpoints ----
    Mutant("checkpoint_not_restored", "restart", CK, "        controller.state[STATE[name]] = value\n",
           "        pass\n", "a resumed controller starts from its initial estimates (the checkpoint is read, not loaded)"),
    Mutant("diag_level_never_raised", "diag", DG, "        if level > self._event[0]:\n            self._event = (level, message)",
           "        if level > STALE:\n            self._event = (level, message)",
           "Diagnostics.raise_level never raises the level: every event is reported as OK"),
    Mutant("late_rule_never_warns", "diag", DG, "    if frac > LATE_WARN:", "    if frac > 1.0:",
           "late samples above 1 % in a report period are not a WARN"),
    Mutant("recorder_ignores_expected_reports", "diag", REC, "        if self.reports_missing:\n            return False\n",
           "", "the recorder's drain ends without the /diagnostics reports riser-hil named in expect_reports",
           tests=("tests/graph/test_record_topics.py::"
                  "test_a_recorder_told_whose_reports_to_expect_drains_until_the_bag_has_them",)),
    # ---- realtime pacing of the plant ----
    Mutant("plant_paced_ahead", "pacing", PLANT_NODE,
           "due = int((time.monotonic() - self.start_wall) * self.rtf / self.period)",
           "due = int(10 * (time.monotonic() - self.start_wall) * self.rtf / self.period)",
           "the realtime plant closes its samples ten times faster than their instants", (RT_PACING,)),
    Mutant("plant_wakes_a_period_late", "pacing", PLANT_NODE,
           "return self.start_wall + (self.k + 1) * self.period / self.rtf - time.monotonic()",
           "return self.start_wall + (self.k + 2) * self.period / self.rtf - time.monotonic()",
           "the realtime plant wakes one period after each sample instant (two samples closed at once)", (RT_PACING,)),
    Mutant("clock_history_10", "message", "riser_msgs_py/riser_msgs_py/contract.py",
           "QOS_CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,",
           "QOS_CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,",
           "/clock's publisher keeps 10 samples: a recorder that lags by more than its port's queue loses /clock",
           (STALLED_RECORDER,)),
    Mutant("watchdog_not_fed", "seam", SEAM_PY,
           "        self._last_command_wall = time.monotonic()\n        if self._tripped:",
           "        if self._tripped:",
           "a command does not feed the watchdog: zero thrust every timeout while commands flow",
           ("tests/graph/test_ros_graph.py::test_actuator_watchdog_and_lifecycle",)),
    Mutant("metrics_history_1", "message", "riser_msgs_py/riser_msgs_py/contract.py",
           'PLANT_METRICS: TopicSpec(PLANT_METRICS, "sensor_msgs/msg/JointState", QOS_MONITOR),',
           'PLANT_METRICS: TopicSpec(PLANT_METRICS, "sensor_msgs/msg/JointState", QOS_LATCHED),',
           "the metrics' publisher keeps 1 sample: a recorder that lags behind loses metrics",
           (STALLED_RECORDER,)),
    Mutant("clock_every_floored", "pacing", PLANT_NODE,
           "max(1, int(round(clock_period / self.period)))", "max(1, int(clock_period / self.period))",
           "hil.clock_period / control.period truncated, not rounded (0.037 / 0.01: /clock every 3rd sample, not 4th)",
           ("tests/graph/test_nodes_inprocess.py::test_the_plant_publishes_clock_every_clock_period",)),
    Mutant("live_normal_scheduling", "pacing", "riser_plant/riser_plant/live_node.py",
           'scheduling = str(self.declare_parameter("scheduling", "idle").value)',
           'scheduling = str(self.declare_parameter("scheduling", "normal").value)',
           "riser-live runs in the ordinary CPU class by default and competes with the rig's nodes",
           ("tests/graph/test_live.py::test_the_bridge_runs_every_thread_on_sched_idle_by_default",)),
    Mutant("idle_main_thread_only", "pacing", "riser_plant/riser_plant/bringup/rt_tuning.py",
           'tids = [int(t) for t in os.listdir("/proc/self/task")]', "tids = [0]",
           "SCHED_IDLE set for the calling thread only: the threads already running (DDS's) stay ordinary",
           ("tests/graph/test_realtime_tuning.py::test_idle_scheduling_puts_every_thread_of_the_process_on_sched_idle_and_new_threads_inherit_it",)),
    Mutant("scipy_at_registry_load", "message", "src/riser_core/_cache.py",
           "_install()\n_skip_scipy_at_registry_load()", "_install()",
           "numba's registries load with scipy's BLAS check: every process that loads a kernel imports scipy.linalg",
           ("tests/core/test_numba_import.py::test_a_process_that_loads_a_kernel_does_not_import_scipy_linalg_and_a_kernel_can_still_use_blas",)),
    Mutant("actuator_imports_numba", "message", A, "from ..jitable import jitable",
           "from .. import _cache  # noqa: F401\nfrom ..jitable import jitable",
           "the actuator module imports numba again: every thruster process pays numba's start-up",
           ("tests/core/test_numba_import.py::test_the_thruster_side_runs_as_plain_python_without_numba_and_the_compiled_loop_compiles_the_same_functions",)),
    Mutant("jitable_inlined", "exact", "src/riser_core/jitable.py", 'register_jitable(inline="never")(fn)',
           'register_jitable(inline="always")(fn)',
           "the plain-Python thruster functions inlined at numba's IR level (changes the fused loop's results)"),
    # ---- multi-host ----
    Mutant("external_node_started_anyway", "multihost", SUPERVISOR, "        if name in external:  # started by the user",
           "        if name in ():  # started by the user", "riser-hil --external plant starts its own plant as well",
           MULTIHOST),
    Mutant("external_params_path_relative", "multihost", SUPERVISOR,
           'cmd = [sys.executable, "-m", module, "--ros-args", "--params-file", str(param_file),',
           'cmd = [sys.executable, "-m", module, "--ros-args", "--params-file", param_file.name,',
           "the node command names params.yaml without its folder (fails when started from elsewhere)", MULTIHOST),
    # ---- the Kalman estimator and the sensor models ----
    Mutant("doubling_sign", "estimator", ES, "M = eye + Gk @ Hk", "M = eye - Gk @ Hk",
           "the doubling iteration solves another Riccati equation than the filter's", EST_TESTS),
    Mutant("gain_without_R", "estimator", ES, "S = C @ P @ C.T + R\n", "S = C @ P @ C.T\n",
           "the steady-state gain ignores the measurement noise", EST_TESTS),
    Mutant("q_d_bandwidth_cube", "estimator", ES, "self.q_d = wb ** 6 *", "self.q_d = wb ** 3 *",
           "q_d no longer places the Butterworth poles at the disturbance bandwidth", EST_TESTS),
    Mutant("predict_without_thrust", "estimator", ES, "acc = ea.Gam[i] * tau", "acc = 0.0 * tau",
           "the applied thrust is not fed to the prediction", EST_TESTS),
    Mutant("late_reading_vs_current_prediction", "estimator", ES, "return y - ea.ring[c, (k - D) % R]",
           "return y - ea.ring[c, k % R]", "a late reading is compared with the prediction of the current sample",
           EST_TESTS),
    Mutant("rate_row_swapped", "estimator", ES, "st[S_EST_V0], st[S_EST_V1], st[S_EST_V3] = o1, o3, o5",
           "st[S_EST_V0], st[S_EST_V1], st[S_EST_V3] = o0, o3, o5", "p_t(w) reported as p(w)", EST_TESTS),
    Mutant("law_differences_despite_estimator", "estimator", L,
           "v0 = _low_pass2(st, S_V0_A, S_V0, st[S_EST_V0] if est else (y0 - st[S_Y0]) / Tc, a)",
           "v0 = _low_pass2(st, S_V0_A, S_V0, (y0 - st[S_Y0]) / Tc, a)",
           "adaptive_inverse_hil differences the estimate instead of reading the estimator's rate", EST_TESTS),
    Mutant("hold_ignored", "sensors", SE, "j = (j // P) * P", "j = j",
           "a slow sensor reports every sample instead of holding its reading", SEN_TESTS),
    Mutant("quantise_truncates", "sensors", SE, "math.floor(v / res + 0.5)", "math.floor(v / res)",
           "quantisation truncates instead of rounding to the nearest step", SEN_TESTS),
    Mutant("noise_per_sample_not_per_reading", "sensors", SE, "gaussian(sa.seed[0], j, STREAM + c)",
           "gaussian(sa.seed[0], k, STREAM + c)", "a held reading gets new noise every sample", SEN_TESTS),
    Mutant("latency_off_by_one", "sensors", SE, "j = k - int(tab[c, C_LATENCY])", "j = k - int(tab[c, C_LATENCY]) + 1",
           "the transport delay is one sample short", SEN_TESTS),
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


# The areas with a test file of their own: a mutant there runs that file first (then, if it passed, the rest of
# the fast tests), so it is caught in seconds instead of after every other fast test.
AREA_TESTS = {"design": "tests/core/test_gains.py", "faults": "tests/core/test_faults.py", "exact": "tests/core/test_exact.py",
              "guard": "tests/core/test_guards.py", "restart": "tests/graph/test_checkpoint.py",
              "diag": "tests/graph/test_diagnostics.py", "sweep": "tests/core/test_sweep.py"}


def run_tests(root: Path, m: Mutant | None = None) -> tuple[bool, str, float]:
    """(tests failed, the first failing test or '', seconds) for the tree at `root`."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(str(root / p) for p in ("src", "riser_msgs_py", "riser_plant",
                                                                                "riser_controller")))
    env.pop("NUMBA_CACHE_DIR", None)
    env["RISER_PLANTED_BUGS"] = "1"  # hypothesis tests report the first failing example without shrinking it
    tests = [t for t in FAST_TESTS if (root / t).exists()]
    if m is not None and m.area in AREA_TESTS:
        tests = [AREA_TESTS[m.area], *(t for t in tests if t != AREA_TESTS[m.area])]
    if m is not None and m.tests:  # ROS tests: each trial on its own domains (RISER_SEAM_DOMAIN, 3 per trial)
        tests = list(m.tests)
        env["RISER_SEAM_DOMAIN"] = str(150 + 3 * (MUTANTS.index(m) % 25))
    t0 = time.monotonic()
    res = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-k", SLOW, *tests],
                         cwd=root, env=env, capture_output=True, text=True, timeout=1800)
    failed = re.findall(r"^FAILED (\S+)", res.stdout, re.M) or re.findall(r"^ERROR (\S+)", res.stdout, re.M)
    last = res.stdout.strip().splitlines()[-1] if res.stdout.strip() else ""
    if res.returncode == 0 and "skipped" in last and "passed" not in last:  # e.g. the multi-host test, not root
        return False, SKIPPED, time.monotonic() - t0
    return res.returncode != 0, (failed[0] if failed else ""), time.monotonic() - t0


def trial(m: Mutant | None) -> tuple[Mutant | None, bool, str, float]:
    with tempfile.TemporaryDirectory(prefix="riser-mutant-") as tmp:
        root = Path(tmp)
        for name in COPY:
            src = REPO / name
            if src.is_dir():
                shutil.copytree(src, root / name, symlinks=True,
                                ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", ".pytest_cache", "_build"))
            else:
                shutil.copy2(src, root / name)
        if m is not None:
            apply(root, m)
        failed, first, secs = run_tests(root, m)
        return m, failed, first, secs


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2, help="mutants tested at once (default 2)")
    ap.add_argument("--only", nargs="+", default=[], metavar="NAME")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    args = ap.parse_args()
    if unknown := sorted(set(args.only) - {m.name for m in MUTANTS}):
        ap.error(f"--only: no mutant named {', '.join(unknown)} (--list shows the {len(MUTANTS)} names)")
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
            status = "caught" if failed else "skipped" if first == SKIPPED else "MISSED"
            print(f"{status:7s} {m.name:32s} {secs:6.0f} s  {first}", flush=True)
    missed = [m for m, failed, first, _ in rows if not failed and first != SKIPPED]
    print("\n| mutant | area | planted bug | caught by | s |\n| --- | --- | --- | --- | --- |")
    for m, failed, first, secs in rows:
        caught_by = ('`' + first.split('::')[-1] + '`') if failed else '(its tests skipped here)' if first == SKIPPED \
            else '**missed**'
        print(f"| `{m.name}` | {m.area} | {m.what} | {caught_by} | {secs:.0f} |")
    skipped = sum(first == SKIPPED for _, _, first, _ in rows)
    print(f"\n{len(rows) - len(missed) - skipped} of {len(rows)} planted bugs caught"
          + (f", {skipped} not tried (their tests skipped here)" if skipped else ""))
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
