"""Sensor models of the three boundary sensors: noise, bias, resolution, update period and latency.

The controller reads p(w) (a laser or a DP position reference), p'(w) (an inclinometer) and p'''(w) (strain
gauges). A real sensor of each kind is modelled, per channel, by five numbers of the `sensors.<channel>`
parameter group (config/sensors.yaml gives realistic values and their sources):

    std         white measurement noise, standard deviation [signal unit]
    bias        constant offset [signal unit]
    resolution  quantisation step Delta [signal unit]; 0 = none
    period      update period of the sensor [s]; 0 = every control sample (sample-and-hold in between)
    latency     transport delay [s]: a reading reaches the controller this long after it was taken

Definition (exact, in control samples k of period Tc; P = period / Tc and L = latency / Tc, whole numbers):

    j(k)   = P floor((k - L) / P), clamped to >= 0    the sample at which the reading in force was taken
    y_r(k) = Q(y(j) + bias + std n(j)),   Q(v) = Delta floor(v / Delta + 1/2)   (Q = identity if Delta = 0)

so a reading is held for P samples and arrives L samples late; n(j) is a standard normal number that depends
only on (seed, j, channel) (splitmix64, as the faults' noise: fault_kernels.gaussian), never on how many numbers were
drawn before. Every driver calls `apply_sensors` once per control sample, in sample order, before the sensor
faults (runs/loops.control_sample headless; the plant node before it publishes), so a headless run and a lockstep
graph run see the same readings bit for bit. `sensors.enabled: false` (paper.yaml) leaves the true signals.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

from .. import _cache  # noqa: F401  (stale-cache guard: imports numba, before every @njit of the package)
from numba import njit

from ..errors import ConfigError
from ..fault_kernels import gaussian

CHANNELS = ("displacement", "slope", "shear")  # index = position in (y0, y1, y3)
UNITS = {"displacement": "m", "slope": "rad", "shear": "1/m^2"}
# the sensor table's columns
C_STD, C_BIAS, C_RES, C_PERIOD, C_LATENCY = range(5)
N_COLS = 5
MAX_SAMPLES = 100_000  # longest period or latency in control samples (100 s at 1 kHz)
STREAM = 1 << 20  # noise streams of the sensors start here (the faults use their fault index)


class SensorArrays(NamedTuple):
    """The sensor models as the compiled loops see them (Sensors.arrays); hist is updated in place."""

    on: np.ndarray  # (1,) int64: 0 = perfect sensors (the readings pass unchanged)
    table: np.ndarray  # (3, N_COLS) float64: std, bias, resolution, period [samples], latency [samples]
    hist: np.ndarray  # (3, R) float64: true readings of the last R samples (ring, index k % R)
    seed: np.ndarray  # (1,) uint64


@njit(cache=True, inline="always")
def quantise(v, res):
    """Q(v) = res floor(v / res + 1/2): the reading rounded to the sensor's resolution (res = 0: unchanged)."""
    if res > 0.0:
        return res * math.floor(v / res + 0.5)
    return v


@njit(cache=True, inline="always")
def _reading(sa, c, k):
    """Channel c's reading at sample k from the true readings in the ring (module docstring)."""
    tab = sa.table
    P = int(tab[c, C_PERIOD])
    j = k - int(tab[c, C_LATENCY])
    if j < 0:
        j = 0
    j = (j // P) * P
    v = sa.hist[c, j % sa.hist.shape[1]] + tab[c, C_BIAS]
    if tab[c, C_STD] > 0.0:
        v += tab[c, C_STD] * gaussian(sa.seed[0], j, STREAM + c)
    return quantise(v, tab[c, C_RES])


@njit(cache=True)
def apply_sensors(sa, k, y0, y1, y3):
    """The readings (p(w), p'(w), p'''(w)) the sensors report at control sample k (module docstring).

    Records the true readings in the history ring first; call it exactly once per sample, in sample order."""
    if sa.on[0] == 0:
        return y0, y1, y3
    hist = sa.hist
    r = k % hist.shape[1]
    hist[0, r], hist[1, r], hist[2, r] = y0, y1, y3
    return _reading(sa, 0, k), _reading(sa, 1, k), _reading(sa, 2, k)


def _samples(key: str, seconds: float, period: float, minimum: int) -> int:
    """`seconds` as a whole number of control periods (>= minimum); a ConfigError if it is not one."""
    n = seconds / period
    k = int(round(n))
    if seconds < 0.0 or abs(n - k) > 1e-6 * max(1.0, n) or not minimum <= k <= MAX_SAMPLES:
        raise ConfigError(f"{key} must be a whole number of control periods ({period:g} s) in "
                          f"{minimum}..{MAX_SAMPLES} periods, got {seconds:g} s")
    return k


class Sensors:
    """The sensor models of the `sensors.*` parameters for control period `period`; `arrays` is what the
    kernels read."""

    def __init__(self, params: Mapping[str, Any], period: float) -> None:
        if not period > 0.0:
            raise ConfigError(f"sensors need a control period > 0, got {period}")
        self.enabled = bool(params["sensors.enabled"])
        self.period = float(period)
        seed = params["sensors.seed"]
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
            raise ConfigError(f"sensors.seed must be an integer in [0, 2^63), got {seed!r}")
        table = np.zeros((3, N_COLS))
        for c, name in enumerate(CHANNELS):
            g = f"sensors.{name}."
            for col, key in ((C_STD, "std"), (C_BIAS, "bias"), (C_RES, "resolution")):
                v = float(params[g + key])
                if not math.isfinite(v) or (key != "bias" and v < 0.0):
                    raise ConfigError(f"{g}{key} must be a finite number{' >= 0' if key != 'bias' else ''}, got {v:g}")
                table[c, col] = v
            per = float(params[g + "period"])
            table[c, C_PERIOD] = _samples(g + "period", per, period, 1) if per > 0.0 else 1
            table[c, C_LATENCY] = _samples(g + "latency", float(params[g + "latency"]), period, 0)
        self.table = table
        depth = int(np.max(table[:, C_PERIOD] + table[:, C_LATENCY])) + 1 if self.enabled else 1
        self.arrays = SensorArrays(np.array([1 if self.enabled else 0], dtype=np.int64), table,
                                   np.zeros((3, depth)), np.array([seed], dtype=np.uint64))

    def apply(self, k: int, y0: float, y1: float, y3: float) -> tuple[float, float, float]:
        """apply_sensors for one sample (the plant node calls this once per sample)."""
        a, b, c = apply_sensors(self.arrays, int(k), float(y0), float(y1), float(y3))
        return float(a), float(b), float(c)

    def variances(self) -> np.ndarray:
        """Per channel the variance of a reading about the truth, std^2 + Delta^2 / 12 (quantisation as uniform
        noise); zeros when the sensors are off. What the estimator takes as its measurement noise."""
        if not self.enabled:
            return np.zeros(3)
        return self.table[:, C_STD] ** 2 + self.table[:, C_RES] ** 2 / 12.0

    def summary(self) -> dict[str, Any]:
        """The sensor models as summary.json lists them (periods and latencies in control samples too)."""
        out: dict[str, Any] = {"enabled": self.enabled, "seed": int(self.arrays.seed[0])}
        for c, name in enumerate(CHANNELS):
            t = self.table[c]
            out[name] = {"std": t[C_STD], "bias": t[C_BIAS], "resolution": t[C_RES],
                         "period_samples": int(t[C_PERIOD]), "latency_samples": int(t[C_LATENCY]),
                         "unit": UNITS[name]}
        return out

    def warm_up(self) -> None:
        """Load the kernel now, on a scratch copy."""
        sa = self.arrays
        apply_sensors(SensorArrays(np.array([1], dtype=np.int64), sa.table, np.zeros_like(sa.hist), sa.seed),
                      0, 0.0, 0.0, 0.0)
