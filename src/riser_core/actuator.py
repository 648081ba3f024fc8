"""The simulated thruster: the true input backlash (4), then the thruster's own limits.

One implementation for the headless loop (kernels.simulate calls `actuator_update`) and the ROS actuator
node (which holds an `Actuator`). Its parameters and state are float vectors with named layouts, so that
the compiled loop can carry them; `Actuator` is the Python face of both.
"""
from __future__ import annotations

from typing import NamedTuple
from collections.abc import Mapping

import numpy as np
from numba import njit

from . import _cache  # noqa: F401  (stale-cache guard: must precede every @njit of the package)

from .errors import ConfigError
from .names import Field, Layout

ACT = Layout("actuator parameters", (
    Field("varrho", "1", "backlash slope (written rho in (4))"),
    Field("B", "N", "backlash crossing, half the play width"),
    Field("tau_min", "N", "lower thrust limit (when sat = 1)"),
    Field("tau_max", "N", "upper thrust limit (when sat = 1)"),
    Field("sat", "1", "1: clamp the thrust to [tau_min, tau_max]"),
))
ACT_STATE = Layout("actuator state", (
    Field("play", "N", "the play operator's memory: its last output before the limits"),
))
U_VARRHO, U_B, U_TMIN, U_TMAX, U_SAT = (ACT[n] for n in ACT.names)
X_PLAY = ACT_STATE["play"]


class ActuatorArrays(NamedTuple):
    """The actuator as the compiled loop sees it (Actuator.arrays)."""

    params: np.ndarray  # ACT
    state: np.ndarray  # ACT_STATE


@njit(cache=True, inline="always")
def backlash(tau_prev, gamma, varrho, B):
    """Backlash (4) as the exact play operator: tau = max(varrho(gamma - B), min(varrho(gamma + B), tau_prev))."""
    lower = varrho * (gamma - B)
    upper = varrho * (gamma + B)
    out = tau_prev
    if out > upper:
        out = upper
    if out < lower:
        out = lower
    return out


@njit(cache=True, inline="always")
def actuator_update(act, act_state, gamma):
    """Command gamma [N] in, applied thrust tau [N] out: backlash (4), then the optional thrust limits."""
    tau = backlash(act_state[X_PLAY], gamma, act[U_VARRHO], act[U_B])
    act_state[X_PLAY] = tau  # the play operator's memory is its unclamped output
    if act[U_SAT] != 0.0:
        if tau > act[U_TMAX]:
            tau = act[U_TMAX]
        if tau < act[U_TMIN]:
            tau = act[U_TMIN]
    return tau


class Actuator:
    """The thruster model with its state; `update` is one command, `reset` a stopped thruster."""

    def __init__(self, varrho: float, B: float, tau_min: float = 0.0, tau_max: float = 0.0) -> None:
        if not varrho > 0.0 or not B >= 0.0:
            raise ConfigError(f"backlash: varrho must be > 0 and B >= 0, got varrho={varrho}, B={B}")
        self.params = np.zeros(len(ACT))
        self.params[U_VARRHO], self.params[U_B] = varrho, B
        if tau_max > tau_min:
            self.params[U_TMIN], self.params[U_TMAX], self.params[U_SAT] = tau_min, tau_max, 1.0
        self.state = np.zeros(len(ACT_STATE))

    @classmethod
    def from_params(cls, params: Mapping) -> Actuator:
        """The true backlash of the scenario (`backlash.varrho`, `backlash.B`: unknown to the controller)."""
        return cls(float(params["backlash.varrho"]), float(params["backlash.B"]))

    @property
    def arrays(self) -> ActuatorArrays:
        return ActuatorArrays(self.params, self.state)

    def update(self, gamma: float) -> float:
        """Command gamma [N] in, applied thrust tau [N] out."""
        return float(actuator_update(self.params, self.state, float(gamma)))

    def reset(self) -> None:
        """A stopped thruster: zero thrust, the play starts again from zero."""
        self.state[:] = 0.0

    def snapshot(self) -> dict[str, float]:
        return ACT_STATE.read(self.state)

    def warm_up(self) -> None:
        """Load the compiled kernel now (numba reads its cache on first call), not at the first command."""
        Actuator(1.0, 0.0).update(0.0)
