"""Fault injection for HIL experiments: a faults file scheduling sensor and thruster faults in simulation time.

A faults file (YAML) lists faults on one of the three boundary sensors the controller reads (displacement
p(w), slope p'(w), shear p'''(w)) or on the thruster (the thrust delivered after the actuator model):

    seed: 7                      # noise and dropouts: splitmix64 of (seed, sample, fault), no RNG state
    faults:
      - {target: displacement, type: bias, start: 2.0, end: 4.0, value: 0.5}   # + 0.5 m
      - {target: slope, type: noise, start: 1.0, std: 1.0e-4}                  # to the end of the run
      - {target: shear, type: delay, start: 0.5, end: 1.5, samples: 3}
      - {target: thruster, type: loss, start: 3.0, fraction: 0.5}

Sensor types: off (the reading is NaN), stuck (the reading of the fault's first sample, repeated), bias
(+ value, in the signal's unit), scale (x factor), noise (+ N(0, std^2)), delay (the true reading `samples`
samples ago; before sample 0: sample 0's), intermittent (NaN with `probability` per sample). Thruster types:
stuck (the thrust of the fault's first sample, held), loss (x (1 - fraction)), off (0 N).

A fault is active at the control samples k whose time t_k = k Tc lies in [start, end) (end omitted: to the end
of the run). Faults on the same target apply in file order (a bias after a scale scales first); a delay reads
the true sensor history. "off" emits NaN, not silence: the sample (and the lockstep loop) goes on, and a
guarded controller sees an invalid reading it must reject (the guards of the controller).

`FaultArrays` (one row per fault) and two functions, `apply_sensor_faults(fa, k, y0, y1, y3)` (a numba kernel, in
riser_core.fault_kernels: the plant, which loads numba anyway) and `apply_thruster_fault(fa, k, tau)` (plain
Python compiled into the loops, riser_core.jitable: the thruster process does not load numba), called by every
driver at each control sample (runs/loops.control_sample, the plant node before it publishes, the actuator
node on the thrust it delivers), so the same file gives the same run headless and in the lockstep graph, bit
for bit. This module itself never imports numba. Noise is counter-based (splitmix64, Steele et al. 2014): the
value at sample k depends only on (seed, k, fault index), never on how many values were drawn before.
"""
from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Any, NamedTuple
from collections.abc import Callable, Mapping

import numpy as np

from .errors import ConfigError
from .fault_table import (F_K0, F_K1, F_KIND, F_PARAM, F_TARGET, K_T_LOSS, K_T_STUCK, N_COLS, NEVER, SENSOR_TYPES,
                          THRUSTER_TYPES)
from .jitable import jitable
from .params import load_yaml_file

SENSORS = ("displacement", "slope", "shear")  # index = position in (y0, y1, y3)
THRUSTER = "thruster"
TARGETS = (*SENSORS, THRUSTER)
UNITS = {"displacement": "m", "slope": "", "shear": "1/m^2", THRUSTER: "N"}  # of a bias or a noise std
MAX_DELAY = 100_000  # samples (100 s at 1 kHz): the history ring's length is the largest delay + 1


class FaultError(ConfigError):
    """A faults file that cannot be used; the message names the file, the fault and what is allowed."""


class FaultArrays(NamedTuple):
    """The faults as the compiled loops see them (Faults.arrays). Updated in place as samples go by."""

    table: np.ndarray  # (n, N_COLS) float64: target index, kind id, k_start, k_end (exclusive), parameter
    state: np.ndarray  # (n,) float64: the value a stuck fault holds (set at its first sample)
    applied: np.ndarray  # (n,) int64: samples the fault was applied to
    hist: np.ndarray  # (3, L) float64: the true sensor readings of the last L samples (ring, index k % L)
    work: np.ndarray  # (3,) float64: scratch for the readings being faulted
    seed: np.ndarray  # (1,) uint64


@functools.cache
def _sensor_kernel() -> Callable[..., tuple[float, float, float]]:
    """fault_kernels.apply_sensor_faults, imported (with numba) at the first sensor sample, not with this module;
    looked up once: the plant calls it every sample."""
    from .fault_kernels import apply_sensor_faults

    return apply_sensor_faults


# ---- the thruster side: plain Python, compiled into the loops that call it (riser_core.jitable) ----
@jitable
def apply_thruster_fault(fa, k, tau):
    """The thrust [N] the faulty thruster delivers at sample k when its model delivers tau."""
    tab = fa.table
    for i in range(tab.shape[0]):
        if int(tab[i, F_TARGET]) != 3 or k < tab[i, F_K0] or k >= tab[i, F_K1]:
            continue
        kind = int(tab[i, F_KIND])
        if kind == K_T_STUCK:
            if fa.applied[i] == 0:
                fa.state[i] = tau
            tau = fa.state[i]
        elif kind == K_T_LOSS:
            tau = tau * (1.0 - tab[i, F_PARAM])
        else:  # K_T_OFF
            tau = 0.0
        fa.applied[i] += 1
    return tau


@jitable
def accept_thrust(held, tau):
    """The plant's input guard: a non-finite thrust is rejected and the thrust held stays in force."""
    if math.isfinite(tau):
        return tau
    return held


# ---- the file ----
def _number(where: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise FaultError(f"{where}: {key} must be a finite number, got {value!r}")
    return float(value)


def _parse_fault(where: str, entry: Any) -> dict[str, Any]:
    """One entry of `faults:` checked and normalised to {target, type, start, end, <parameter>}."""
    if not isinstance(entry, Mapping):
        raise FaultError(f"{where}: expected a mapping with target, type, start, got {type(entry).__name__}")
    target = entry.get("target")
    if target not in TARGETS:
        raise FaultError(f"{where}: target must be one of {', '.join(TARGETS)}, got {target!r}")
    types = THRUSTER_TYPES if target == THRUSTER else SENSOR_TYPES
    kind = entry.get("type")
    if kind is False:  # YAML 1.1 reads an unquoted `off` as false
        kind = "off"
    if kind not in types:
        raise FaultError(f"{where}: type of a {target} fault must be one of {', '.join(types)}, got {kind!r}")
    param = types[kind][1]
    allowed = {"target", "type", "start", "end"} | ({param} if param else set())
    extra = sorted(set(map(str, entry)) - allowed)
    if extra:
        raise FaultError(f"{where}: unknown key(s) {', '.join(extra)} for a {target} {kind} fault; allowed: "
                         f"{', '.join(sorted(allowed))}")
    if "start" not in entry:
        raise FaultError(f"{where}: start (simulation time [s]) is required")
    start = _number(where, "start", entry["start"])
    end = _number(where, "end", entry["end"]) if entry.get("end") is not None else None
    if start < 0 or (end is not None and not end > start):
        raise FaultError(f"{where}: need 0 <= start < end, got start = {start:g}, end = {end}")
    out: dict[str, Any] = {"target": target, "type": kind, "start": start, "end": end}
    if param is None:
        return out
    if param not in entry:
        raise FaultError(f"{where}: a {target} {kind} fault needs {param}")
    if param == "samples":
        n = entry[param]
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_DELAY:
            raise FaultError(f"{where}: samples must be an integer in 1..{MAX_DELAY}, got {n!r}")
        out[param] = n
        return out
    v = _number(where, param, entry[param])
    if param == "probability" and not 0.0 < v <= 1.0:
        raise FaultError(f"{where}: probability must be in (0, 1], got {v:g}")
    if param == "fraction" and not 0.0 <= v <= 1.0:
        raise FaultError(f"{where}: fraction must be in [0, 1], got {v:g}")
    if param == "std" and v < 0.0:
        raise FaultError(f"{where}: std must be >= 0, got {v:g}")
    out[param] = v
    return out


def parse(doc: Any, source: str) -> tuple[int, list[dict[str, Any]]]:
    """(seed, normalised faults) of a parsed faults file; FaultError naming `source` and the entry if invalid."""
    if doc is None:
        return 0, []
    if not isinstance(doc, Mapping):
        raise FaultError(f"{source}: expected a mapping with 'faults:' (and optionally 'seed:'), got "
                         f"{type(doc).__name__}")
    extra = sorted(set(map(str, doc)) - {"seed", "faults"})
    if extra:
        raise FaultError(f"{source}: unknown key(s) {', '.join(extra)}; allowed: faults, seed")
    seed = doc.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise FaultError(f"{source}: seed must be an integer in [0, 2^63), got {seed!r}")
    entries = doc.get("faults") or []
    if not isinstance(entries, list):
        raise FaultError(f"{source}: faults must be a list of faults, got {type(entries).__name__}")
    return seed, [_parse_fault(f"{source}: fault {i + 1}", e) for i, e in enumerate(entries)]


def read_file(path: str | Path) -> tuple[int, list[dict[str, Any]]]:
    """Read and check a faults file."""
    p = Path(path)
    return parse(load_yaml_file(p, "faults file", FaultError), str(p))


def _first_sample(t: float, period: float) -> int:
    """The first control sample k with k period >= t (to round-off)."""
    return int(math.ceil(t / period - 1e-9))


def label(f: Mapping[str, Any]) -> str:
    """A fault in one short phrase, e.g. 'displacement bias 0.5 m from 2 s to 4 s'."""
    param = (SENSOR_TYPES if f["target"] != THRUSTER else THRUSTER_TYPES)[f["type"]][1]
    value = ""
    if param == "value" or param == "std":
        value = f" {f[param]:g} {UNITS[f['target']]}".rstrip()
    elif param == "samples":
        value = f" {f[param]} samples"
    elif param is not None:
        value = f" {f[param]:g}"
    end = "" if f["end"] is None else f" to {f['end']:g} s"
    return f"{f['target']} {f['type']}{value} from {f['start']:g} s{end}"  # no comma: it is a CSV column in exports


class Faults:
    """A checked faults schedule compiled for one control period; `arrays` is what the kernels read."""

    def __init__(self, faults: list[dict[str, Any]], period: float, seed: int = 0, source: str = "") -> None:
        if not period > 0.0:
            raise FaultError(f"faults need a control period > 0, got {period}")
        self.faults, self.period, self.seed, self.source = faults, float(period), int(seed), source
        n = len(faults)
        table = np.zeros((n, N_COLS))
        delay = 0
        for i, f in enumerate(faults):
            types = THRUSTER_TYPES if f["target"] == THRUSTER else SENSOR_TYPES
            kind, param = types[f["type"]]
            table[i, F_TARGET] = TARGETS.index(f["target"])
            table[i, F_KIND] = kind
            table[i, F_K0] = _first_sample(f["start"], period)
            table[i, F_K1] = NEVER if f["end"] is None else _first_sample(f["end"], period)
            table[i, F_PARAM] = float(f[param]) if param else 0.0
            if f["type"] == "delay":
                delay = max(delay, int(f["samples"]))
        self.arrays = FaultArrays(table, np.zeros(n), np.zeros(n, dtype=np.int64), np.zeros((3, delay + 1)),
                                  np.zeros(3), np.array([seed], dtype=np.uint64))

    @classmethod
    def from_file(cls, path: str | Path, period: float) -> Faults:
        seed, faults = read_file(path)
        return cls(faults, period, seed, str(path))

    @classmethod
    def from_params(cls, params: Mapping[str, Any], period: float) -> Faults:
        """The faults of `faults.file` (none if it is empty) for control period `period` [s]."""
        path = str(params.get("faults.file", "") or "")
        return cls.from_file(path, period) if path else cls([], period)

    def __len__(self) -> int:
        return len(self.faults)

    def sensors(self, k: int, y0: float, y1: float, y3: float) -> tuple[float, float, float]:
        """apply_sensor_faults for one sample (the plant node calls this once per sample)."""
        a, b, c = _sensor_kernel()(self.arrays, int(k), float(y0), float(y1), float(y3))
        return float(a), float(b), float(c)

    def thruster(self, k: int, tau: float) -> float:
        """apply_thruster_fault for one sample (the actuator node calls this once per new command)."""
        return float(apply_thruster_fault(self.arrays, int(k), float(tau)))

    def active(self, k: int, targets: tuple[str, ...] = TARGETS) -> list[int]:
        """Indices of the faults on `targets` active at sample k."""
        t = self.arrays.table
        return [i for i, f in enumerate(self.faults)
                if f["target"] in targets and t[i, F_K0] <= k < t[i, F_K1]]

    def labels(self, targets: tuple[str, ...] = TARGETS) -> list[str]:
        """'f<i>: <label>' of every fault on `targets` (the /riser/faults names)."""
        return [f"f{i + 1}: {label(f)}" for i, f in enumerate(self.faults) if f["target"] in targets]

    def summary(self) -> list[dict[str, Any]]:
        """Every fault as summary.json lists it: the file's entry, its first and end sample, samples applied."""
        t = self.arrays.table
        return [{**f, "label": label(f), "k_start": int(t[i, F_K0]),
                 "k_end": None if f["end"] is None else int(t[i, F_K1]), "samples_applied": int(self.arrays.applied[i])}
                for i, f in enumerate(self.faults)]

    def warm_up(self) -> None:
        """Load the sensor kernel now (numba reads its cache on first call), on a scratch copy: what the plant
        calls; the thruster side is plain Python and needs nothing loaded."""
        scratch = Faults([{"target": "slope", "type": "noise", "start": 0.0, "end": None, "std": 1.0}], 1.0)
        scratch.sensors(0, 0.0, 0.0, 0.0)
