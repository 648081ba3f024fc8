"""Compiled (numba) kernels of the FD plant: the step, d(t), the sensors' boundary signals and the metrics.

These functions are the single implementation of the plant numerics. The ROS plant node calls
`plant_advance` once per sample; the headless fused loop (runs/loops.simulate_fd) calls `advance_in_block`
between control samples. Both drivers step the plant through the same code, so they give the same numbers.
This module knows nothing of the controller: what drives the thrust lives in control/ and runs/.
Array layouts are the names tables of tables/layouts.py (index constants below are taken from them).
No fastmath: results must not depend on inlining.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .. import _cache  # noqa: F401  (stale-cache guard: imports numba, before every @njit of the package)
from numba import njit

from ..tables.layouts import COEF, FIRST_OFS, METRICS

# ---- plant coefficients (layouts.COEF) ----
C_DT, C_BEND, C_TEN, C_INV_RHO = COEF["dt"], COEF["bend"], COEF["ten"], COEF["inv_rho"]
C_M_TOP, C_T_DX, C_EI_DX3, C_HALF_DX, C_DX = COEF["m_top"], COEF["T_dx"], COEF["EI_dx3"], COEF["half_dx"], COEF["dx"]
C_D_MEAN, C_F_ON, C_F_VAR_A, C_F_VAR_W = COEF["d_mean"], COEF["f_on"], COEF["f_var_a"], COEF["f_var_w"]
C_B_IN, C_C_IN, C_B_TOP, C_C_TOP = COEF["b_in"], COEF["c_in"], COEF["b_top"], COEF["c_top"]
C_FIRST_OFS = FIRST_OFS  # the Taylor-start coefficients stand this many slots after the central-step ones

# ---- metric accumulator (layouts.METRICS) ----
M_MAX_P, M_MAX_TIP, M_LAST_OUT = METRICS["max_abs_p"], METRICS["max_abs_p_tip"], METRICS["last_out_of_band"]
M_BAND, M_RMS_T0, M_RMS_SUM, M_RMS_TIME = METRICS["band"], METRICS["rms_t0"], METRICS["rms_sum"], METRICS["rms_time"]
M_TAU2, M_MAX_TAU, M_MAX_GAMMA = METRICS["int_tau2"], METRICS["max_abs_tau"], METRICS["max_abs_gamma"]


class PlantArrays(NamedTuple):
    """The arrays every plant kernel reads (plant.Plant.arrays): state, coefficients, loads, d(t) table."""

    dp: np.ndarray  # p^n - p^{n-1} on nodes 0..N (at n = 0: dt v0)
    p: np.ndarray  # p^n
    coef: np.ndarray  # layouts.COEF
    d_amp: np.ndarray  # d(t) sinusoids: amplitudes [N], ...
    d_om: np.ndarray  # ... angular frequencies [rad/s], ...
    d_ph: np.ndarray  # ... phases [rad]
    f_shape: np.ndarray  # f(s,t) spatial shape on the nodes [N/m]
    dtable: np.ndarray  # d(t) tabulated for one block of steps (new_dist_table)


DIST_SHIFT = 12
DIST_BLOCK = 1 << DIST_SHIFT  # d(t) is tabulated in blocks of this many steps


def new_dist_table():
    """Table of d(t) for one block of steps; slot DIST_BLOCK holds the block number it is valid for."""
    table = np.zeros(DIST_BLOCK + 1)
    table[DIST_BLOCK] = -1.0
    return table


@njit(cache=True)
def _dist_fill(table, block, dt, d_mean, d_amp, d_om, d_ph):
    """Tabulate d at steps block*DIST_BLOCK + k: exact sin/cos at the block start, then phasor rotation.

    The values at a step depend only on the step index, never on how a driver splits a run into calls,
    so headless chunks and one-ROS-sample-at-a-time runs see bit-identical disturbances.
    """
    n_first = block * DIST_BLOCK
    table[:DIST_BLOCK] = d_mean
    for j in range(d_amp.shape[0]):
        ph = d_om[j] * (n_first * dt) + d_ph[j]
        c, s = math.cos(ph), math.sin(ph)
        cd, sd = math.cos(d_om[j] * dt), math.sin(d_om[j] * dt)
        a = d_amp[j]
        for i in range(DIST_BLOCK):
            table[i] += a * s
            c, s = c * cd - s * sd, s * cd + c * sd
    table[DIST_BLOCK] = block


@njit(cache=True, inline="always")
def dist_at(table, n, dt, d_mean, d_amp, d_om, d_ph):
    """d(t_n) [N] from the block table (refilled when n leaves the tabulated block)."""
    return table[n - dist_block(table, n, dt, d_mean, d_amp, d_om, d_ph)]


@njit(cache=True, inline="always")
def boundary_signals(p, dx):
    """(p(w), p'(w), p'''(w)) exactly as the discrete vessel equation uses them (fd.py)."""
    N = p.shape[0] - 1
    slope = (p[N] - p[N - 1]) / dx
    third = -(p[N - 2] - 2.0 * p[N - 1] + p[N]) / (dx * dx * dx)
    return p[N], slope, third


@njit(cache=True, inline="always")
def _step_nodes(dp, p, coef, first, f_shape, fmod, tau, d):
    """One FD step in summed (increment) form, in place: dp_i <- B dp_i + C acc_i, p_i <- p_i + dp_i.

    dp = p^n - p^{n-1} and p = p^n on entry; dp = p^{n+1} - p^n and p = p^{n+1} on return. This is the
    central-difference scheme p^{n+1} = (2 p^n - (1 - g) p^{n-1} + dt^2 acc)/(1 + g) rewritten so that
    round-off does not accumulate in 2 p^n - p^{n-1} (omega dt is ~1e-6 for the lowest modes).
    acc_i = -EI/rho D4 p_i + T/rho D2 p_i + f_i/rho (ghosts p_-1 = p_1, p_N+1 = 2 p_N - p_N-1), and at the
    vessel node (tau + d - T p'_w + EI p'''_w + f_N dx/2) / (m + rho dx/2). (B, C) fold the damping in:
    ((1 - g)/(1 + g), dt^2/(1 + g)) for the central step, (1 - g, dt^2/2) for the Taylor start with
    dp = dt v0. This is the only implementation of the stencil.
    """
    N = p.shape[0] - 1
    o = C_FIRST_OFS if first else 0
    b_in, c_in = coef[C_B_IN + o], coef[C_C_IN + o]
    bend, ten = coef[C_BEND], coef[C_TEN]
    fr = fmod * coef[C_INV_RHO]
    # the two top rows first, from the old values (the sweep below overwrites p in place)
    acc_n1 = (-bend * (p[N - 3] - 4.0 * p[N - 2] + 5.0 * p[N - 1] - 2.0 * p[N])  # ghost p_N+1 = 2 p_N - p_N-1
              + ten * (p[N - 2] - 2.0 * p[N - 1] + p[N]) + fr * f_shape[N - 1])
    acc_n = (tau + d - coef[C_T_DX] * (p[N] - p[N - 1]) - coef[C_EI_DX3] * (p[N - 2] - 2.0 * p[N - 1] + p[N])
             + fmod * f_shape[N] * coef[C_HALF_DX]) / coef[C_M_TOP]  # (3) with half a segment lumped in
    pm2, pm1, p0, p1 = p[1], p[2], p[3], p[4]  # old p_1..p_4
    # i = 1: ghost p_-1 = p_1, p_0 = 0
    acc = -bend * (7.0 * pm2 - 4.0 * pm1 + p0) + ten * (-2.0 * pm2 + pm1) + fr * f_shape[1]
    dp[1] = b_in * dp[1] + c_in * acc
    p[1] = pm2 + dp[1]
    # i = 2: p_0 = 0
    acc = -bend * (-4.0 * pm2 + 6.0 * pm1 - 4.0 * p0 + p1) + ten * (pm2 - 2.0 * pm1 + p0) + fr * f_shape[2]
    dp[2] = b_in * dp[2] + c_in * acc
    p[2] = pm1 + dp[2]
    for i in range(3, N - 1):  # rolling window of old values p_i-2 .. p_i+1; p_i+2 is not yet overwritten
        p2 = p[i + 2]
        acc = (-bend * (pm2 - 4.0 * pm1 + 6.0 * p0 - 4.0 * p1 + p2) + ten * (pm1 - 2.0 * p0 + p1)
               + fr * f_shape[i])
        dp[i] = b_in * dp[i] + c_in * acc
        p[i] = p0 + dp[i]
        pm2, pm1, p0, p1 = pm1, p0, p1, p2
    dp[N - 1] = b_in * dp[N - 1] + c_in * acc_n1
    p[N - 1] = p[N - 1] + dp[N - 1]
    dp[N] = coef[C_B_TOP + o] * dp[N] + coef[C_C_TOP + o] * acc_n
    p[N] = p[N] + dp[N]


@njit(cache=True, inline="always")
def _load_modulation(coef, t):
    """u(t)|u(t)| of the current load (0 when there is none)."""
    if coef[C_F_ON] == 0.0:
        return 0.0
    u = 1.0 + coef[C_F_VAR_A] * math.sin(coef[C_F_VAR_W] * t)
    return u * abs(u)


MAX_P_EVERY = 16  # max over s of |p| is sampled every this many steps (a power of two; 3.2e-4 s at dt = 2e-5)


@njit(cache=True, inline="always")
def _max_abs(p):
    amax = 0.0
    for i in range(p.shape[0]):
        a = abs(p[i])
        if a > amax:
            amax = a
    return amax


@njit(cache=True)
def dist_block(dtable, n, dt, d_mean, d_amp, d_om, d_ph):
    """Make sure dtable holds the block of step n; return the step index of its first entry.

    Not inlined and never called per step: a call with array arguments inside a hot loop costs ~100 ns.
    """
    block = n >> DIST_SHIFT
    if dtable[DIST_BLOCK] != block:
        _dist_fill(dtable, block, dt, d_mean, d_amp, d_om, d_ph)
    return block << DIST_SHIFT


@njit(cache=True, inline="always")
def advance_in_block(dp, p, coef, f_shape, dtable, offset, tau, gamma, n0, n1, track):
    """FD steps n0..n1-1 (all inside the tabulated block starting at step `offset`) with tau held.

    Accumulates into `track` the metrics of every interval [t_m, t_m + dt) with p = p(t_m); max over s of
    |p| is sampled every MAX_P_EVERY steps. This loop is the plant for both drivers.
    """
    dt = coef[C_DT]
    N = p.shape[0] - 1
    max_p, max_tip, last_out = track[M_MAX_P], track[M_MAX_TIP], track[M_LAST_OUT]
    band, rms_t0, rms_sum, rms_time = track[M_BAND], track[M_RMS_T0], track[M_RMS_SUM], track[M_RMS_TIME]
    for m in range(n0, n1):
        t = m * dt
        if m & (MAX_P_EVERY - 1) == 0:
            a = _max_abs(p)
            if a > max_p:
                max_p = a
        tip = abs(p[N])
        if tip > max_tip:
            max_tip = tip
        if tip > band:
            last_out = t
        if t >= rms_t0:
            rms_sum += p[N] * p[N] * dt
            rms_time += dt
        _step_nodes(dp, p, coef, m == 0, f_shape, _load_modulation(coef, t), tau, dtable[m - offset])
    track[M_MAX_P], track[M_MAX_TIP], track[M_LAST_OUT] = max_p, max_tip, last_out
    track[M_RMS_SUM], track[M_RMS_TIME] = rms_sum, rms_time
    track[M_TAU2] += tau * tau * ((n1 - n0) * dt)  # tau is constant over the call
    a = abs(tau)
    if a > track[M_MAX_TAU]:
        track[M_MAX_TAU] = a
    a = abs(gamma)
    if a > track[M_MAX_GAMMA]:
        track[M_MAX_GAMMA] = a


@njit(cache=True)
def plant_advance(pa, tau, gamma, n0, nsteps, track):
    """Advance `nsteps` FD steps of the plant `pa` (PlantArrays) from step n0 with tau [N] held (zero-order
    hold), accumulating the metrics into `track` (layouts.METRICS). The ROS plant node calls this once per
    sensor sample."""
    n = n0
    n_end = n0 + nsteps
    while n < n_end:
        offset = dist_block(pa.dtable, n, pa.coef[C_DT], pa.coef[C_D_MEAN], pa.d_amp, pa.d_om, pa.d_ph)
        seg_end = min(n_end, offset + DIST_BLOCK)
        advance_in_block(pa.dp, pa.p, pa.coef, pa.f_shape, pa.dtable, offset, tau, gamma, n, seg_end, track)
        n = seg_end
