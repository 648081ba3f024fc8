"""The simulated thruster: the true input backlash (4), then the thruster's own limits.

One implementation for the headless loop (runs/loops.control_sample calls `actuator_update`) and the ROS actuator
node (which holds an `Actuator`). Its parameters and state are float vectors with named layouts, so that
the compiled loop can carry them; `Actuator` is the Python face of both. The two functions are plain Python
(riser_core.jitable): the node runs them as such and never imports numba; the loop compiles them in.

Per control sample k (period Tc, command gamma_k held over [t_k, t_k + Tc)):

    u_p = clamp(s_{k-1}, varrho (gamma_k - B), varrho (gamma_k + B))   play (4), the exact operator
    u_s = clamp(u_p, -tau_max, tau_max)                                 saturation (tau_max > 0)
    u_k = clamp(u_s, u_{k-1} - rate_max Tc, u_{k-1} + rate_max Tc)      rate limit (rate_max > 0)
    s_k = u_k                                                           no windup (below)
    tau_k = a tau_{k-1} + (1 - a) u_k,  a = exp(-Tc / T_l)              first-order lag (T_l > 0)

Each of tau_max, rate_max, T_l (`thruster.*`) is off when 0; all off is the plain backlash (4). The limits act
on the physical thrust after the play (a limit on the command would stop anything from crossing a play wider
than the thrust range), and the play's memory is the limited set-point u_k: the play never stores thrust the
thruster does not have, so a command reversal acts on the thrust at once instead of first unwinding an
excess. The lag is the exact discretisation of T_l dtau/dt = u - tau with u held over the sample, so
|tau_k - tau_{k-1}| <= rate_max Tc holds with the lag too (its increment is a convex combination of bounded
increments).
"""
from __future__ import annotations

import math
from typing import NamedTuple
from collections.abc import Mapping

import numpy as np

from ..errors import ConfigError
from ..jitable import jitable
from ..sampling import steps_in
from ..tables.fields import Field, Layout

ACT = Layout("actuator parameters", (
    Field("varrho", "1", "backlash slope (written rho in (4))"),
    Field("B", "N", "backlash crossing, half the play width"),
    Field("tau_max", "N", "thrust limit |tau| <= tau_max after the play; 0 = off"),
    Field("rate_max", "N/s", "thrust rate limit |dtau/dt| <= rate_max; 0 = off"),
    Field("time_constant", "s", "first-order propeller lag T_l; 0 = off"),
))
ACT_STATE = Layout("actuator state", (
    Field("play", "N", "the play operator's memory: the limited thrust set-point u_k"),
    Field("tau", "N", "the thrust delivered (the lag's output)"),
))
U_VARRHO, U_B, U_TMAX, U_RMAX, U_TLAG = (ACT[n] for n in ACT.names)
X_PLAY, X_TAU = ACT_STATE["play"], ACT_STATE["tau"]


class ActuatorArrays(NamedTuple):
    """The actuator as the compiled loop sees it (Actuator.arrays)."""

    params: np.ndarray  # ACT
    state: np.ndarray  # ACT_STATE


@jitable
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


@jitable
def actuator_update(act, act_state, gamma, Tc):
    """Command gamma [N] in, applied thrust tau [N] out (held for the control period Tc [s]): backlash (4),
    then saturation, rate limit and lag (each off when its parameter is 0)."""
    prev = act_state[X_PLAY]
    tau = backlash(prev, gamma, act[U_VARRHO], act[U_B])
    tmax = act[U_TMAX]
    if tmax > 0.0:
        if tau > tmax:
            tau = tmax
        if tau < -tmax:
            tau = -tmax
    if act[U_RMAX] > 0.0:
        step = act[U_RMAX] * Tc
        if tau > prev + step:
            tau = prev + step
        if tau < prev - step:
            tau = prev - step
    act_state[X_PLAY] = tau  # no windup: the play's memory is the limited set-point
    if act[U_TLAG] > 0.0:
        a = math.exp(-Tc / act[U_TLAG])
        tau = a * act_state[X_TAU] + (1.0 - a) * tau
    act_state[X_TAU] = tau
    return tau


class Actuator:
    """The thruster model with its state; `update` is one command (held for `period`), `reset` a stopped
    thruster."""

    def __init__(self, varrho: float, B: float, tau_max: float = 0.0, rate_max: float = 0.0,
                 time_constant: float = 0.0, period: float = 0.0) -> None:
        if not varrho > 0.0 or not B >= 0.0:
            raise ConfigError(f"backlash: varrho must be > 0 and B >= 0, got varrho={varrho}, B={B}")
        for key, value in (("tau_max", tau_max), ("rate_max", rate_max), ("time_constant", time_constant)):
            if not (value >= 0.0 and math.isfinite(value)):
                raise ConfigError(f"thruster.{key} must be >= 0 (0 = off), got {value:g}")
        if (rate_max > 0.0 or time_constant > 0.0) and not period > 0.0:
            raise ConfigError(f"thruster.rate_max and thruster.time_constant need a control period > 0, got {period:g}")
        self.params = np.zeros(len(ACT))
        self.params[U_VARRHO], self.params[U_B] = varrho, B
        self.params[U_TMAX], self.params[U_RMAX], self.params[U_TLAG] = tau_max, rate_max, time_constant
        self.period = float(period)
        self.state = np.zeros(len(ACT_STATE))

    @classmethod
    def from_params(cls, params: Mapping) -> Actuator:
        """The true backlash of the scenario (`backlash.varrho`, `backlash.B`: unknown to the controller) and the
        thruster limits (`thruster.tau_max`, `rate_max`, `time_constant`), applied every control period (the
        grid's sample of `control.period`, as every driver computes it)."""
        dt = float(params["grid.dt"])
        period = steps_in(float(params["control.period"]), dt, "control.period") * dt
        return cls(float(params["backlash.varrho"]), float(params["backlash.B"]), float(params["thruster.tau_max"]),
                   float(params["thruster.rate_max"]), float(params["thruster.time_constant"]), period)

    @property
    def arrays(self) -> ActuatorArrays:
        return ActuatorArrays(self.params, self.state)

    def update(self, gamma: float) -> float:
        """Command gamma [N] in, applied thrust tau [N] out."""
        return float(actuator_update(self.params, self.state, float(gamma), self.period))

    def reset(self) -> None:
        """A stopped thruster: zero thrust, the play starts again from zero."""
        self.state[:] = 0.0

    def snapshot(self) -> dict[str, float]:
        return ACT_STATE.read(self.state)

    def describe(self) -> str:
        """One line for logs: the backlash and the limits that are on."""
        p = ACT.read(self.params)
        parts = [f"backlash varrho = {p['varrho']:g}, B = {p['B']:g} N"]
        for key, unit in (("tau_max", "N"), ("rate_max", "N/s"), ("time_constant", "s")):
            if p[key] > 0.0:
                parts.append(f"{key} = {p[key]:g} {unit}")
        return ", ".join(parts)
