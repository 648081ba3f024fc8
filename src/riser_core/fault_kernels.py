"""The sensor side of the faults (riser_core.faults) as numba kernels: counter-based noise and
`apply_sensor_faults`, which the plant node and the compiled loops call once per control sample.

Kept apart from riser_core.faults so that importing the faults (a thruster process, the launcher) does not
import numba; the plant loads numba anyway. The fault table's layout and kinds are riser_core.fault_table's.
"""
from __future__ import annotations

import math

import numpy as np

from . import _cache  # noqa: F401  (stale-cache guard: imports numba, before every @njit of the package)
from numba import njit

from .fault_table import (F_K0, F_K1, F_KIND, F_PARAM, F_TARGET, K_BIAS, K_DELAY, K_INTERMITTENT, K_NOISE, K_OFF,
                     K_SCALE, K_STUCK)


# ---- counter-based noise ----
@njit(cache=True, inline="always")
def splitmix64(x):
    """One splitmix64 output for the uint64 counter x (Steele, Lea, Flood 2014; Vigna's constants)."""
    z = x + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(cache=True, inline="always")
def uniform01(seed, k, fault, stream):
    """A uniform number in (0, 1] from (seed, sample k, fault index, stream): 53 bits of a splitmix64 hash chain."""
    h = splitmix64(seed ^ splitmix64(np.uint64(k)))
    h = splitmix64(h ^ np.uint64(fault * 2 + stream))
    return (float(h >> np.uint64(11)) + 1.0) * (1.0 / 9007199254740992.0)


@njit(cache=True, inline="always")
def gaussian(seed, k, fault):
    """A standard normal number (Box-Muller on two counter-based uniforms) for (seed, sample k, fault)."""
    u1 = uniform01(seed, k, fault, 0)
    u2 = uniform01(seed, k, fault, 1)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


# ---- the kernels every driver calls once per control sample ----
@njit(cache=True)
def apply_sensor_faults(fa, k, y0, y1, y3):
    """The readings (p(w), p'(w), p'''(w)) of sample k as the faulty sensors report them.

    Records the true readings in the history ring first (a delay reads them), then applies every sensor fault
    active at k, in table order. Call it exactly once per sample, in sample order."""
    tab = fa.table
    if tab.shape[0] == 0:
        return y0, y1, y3
    hist, w = fa.hist, fa.work
    L = hist.shape[1]
    j = k % L
    hist[0, j], hist[1, j], hist[2, j] = y0, y1, y3
    w[0], w[1], w[2] = y0, y1, y3
    seed = fa.seed[0]
    for i in range(tab.shape[0]):
        tgt = int(tab[i, F_TARGET])
        if tgt > 2 or k < tab[i, F_K0] or k >= tab[i, F_K1]:
            continue
        kind = int(tab[i, F_KIND])
        par = tab[i, F_PARAM]
        if kind == K_OFF:
            w[tgt] = np.nan
        elif kind == K_STUCK:
            if fa.applied[i] == 0:
                fa.state[i] = w[tgt]
            w[tgt] = fa.state[i]
        elif kind == K_BIAS:
            w[tgt] = w[tgt] + par
        elif kind == K_SCALE:
            w[tgt] = w[tgt] * par
        elif kind == K_NOISE:
            w[tgt] = w[tgt] + par * gaussian(seed, k, i)
        elif kind == K_DELAY:
            w[tgt] = hist[tgt, max(k - int(par), 0) % L]
        elif kind == K_INTERMITTENT:
            if uniform01(seed, k, i, 0) <= par:
                w[tgt] = np.nan
        fa.applied[i] += 1
    return w[0], w[1], w[2]
