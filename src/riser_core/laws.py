"""Compiled (numba) control laws: one sample of boundary signals in, the command gamma [N] out.

Each law reads its gain vector (layouts.GAINS[law]) and updates the controller state vector (layouts.STATE)
in place; `controller_update` dispatches on the law id of registry.LAW_IDS. The index constants below are
taken from those tables (plain integers: numba freezes them at compile time and its cache keeps working).
Time derivatives are backward differences at the control period Tc (Remark 1); the adaptive laws are
integrated with explicit Euler at Tc. No fastmath: results must not depend on inlining.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from . import _cache  # noqa: F401  (stale-cache guard: must precede every @njit of the package)

from .layouts import GAINS, STATE
from .registry import LAW_IDS

# ---- law ids (registry.LAWS order) ----
L_NONE = LAW_IDS["none"]
L_ADAPTIVE_INVERSE = LAW_IDS["adaptive_inverse"]
L_HE2011 = LAW_IDS["he2011"]
L_ANTI_SAT = LAW_IDS["anti_saturation"]

# ---- controller state (layouts.STATE) ----
S_INIT, S_GAMMA, S_X, S_TAU_D = STATE["init"], STATE["gamma"], STATE["x"], STATE["tau_d"]
S_Y0, S_Y1, S_Y3 = STATE["y0_prev"], STATE["y1_prev"], STATE["y3_prev"]
S_V0, S_V1, S_V3 = STATE["v0"], STATE["v1"], STATE["v3"]
S_ALPHA, S_LAMBDA, S_TAU_D_PREV = STATE["alpha"], STATE["lambda_hat"], STATE["tau_d_prev"]
S_D_HAT, S_T_HAT, S_EI_HAT = STATE["D_hat"], STATE["T_hat"], STATE["EI_hat"]
S_DA_HAT, S_M_HAT, S_XI = STATE["d_a_hat"], STATE["m_hat"], STATE["xi"]

# ---- adaptive_inverse gains ----
_G = GAINS["adaptive_inverse"]
G_KAPPA1, G_KAPPA2, G_KAPPA3 = _G["kappa1"], _G["kappa2"], _G["kappa3"]
G_VS1, G_VS2, G_VS3, G_VS4, G_VS5 = (_G[f"varsigma{i}"] for i in range(1, 6))
G_VARRHO, G_BETA, G_NU, G_BM = _G["varrho"], _G["beta"], _G["nu"], _G["B_m"]
G_ADAPT, G_LAMBDA_MAX, G_TAU_MAX = _G["adapt"], _G["lambda_max"], _G["tau_max"]
# ---- he2011 gains ----
_H = GAINS["he2011"]
H_K, H_K1, H_K2, H_M, H_DA, H_DBAR = _H["k"], _H["k1"], _H["k2"], _H["m"], _H["d_a"], _H["D_bar"]
# ---- anti_saturation gains ----
_A = GAINS["anti_saturation"]
A_K1, A_K2, A_K3, A_K4, A_K5 = (_A[f"k{i}"] for i in range(1, 6))
A_B1, A_B2, A_B3, A_B4 = (_A[f"beta{i}"] for i in range(1, 5))
A_S1, A_S2, A_S3, A_S4 = (_A[f"sigma{i}"] for i in range(1, 5))
A_SIGMA, A_TMAX, A_TMIN = _A["sigma"], _A["tau_max"], _A["tau_min"]


class ControllerArrays(NamedTuple):
    """A controller as the compiled loop sees it (controllers.Controller.arrays)."""

    kind: int  # law id (registry.LAW_IDS)
    gains: np.ndarray  # layouts.GAINS[law]
    state: np.ndarray  # layouts.STATE


@njit(cache=True, inline="always")
def _differences(st, y0, y1, y3, Tc):
    """Backward differences of the boundary signals (Remark 1); zero at the first sample (no history)."""
    if st[S_INIT] == 0.0:
        st[S_Y0], st[S_Y1], st[S_Y3] = y0, y1, y3
    v0 = (y0 - st[S_Y0]) / Tc
    v1 = (y1 - st[S_Y1]) / Tc
    v3 = (y3 - st[S_Y3]) / Tc
    st[S_Y0], st[S_Y1], st[S_Y3] = y0, y1, y3
    st[S_V0], st[S_V1], st[S_V3] = v0, v1, v3
    return v0, v1, v3


@njit(cache=True, inline="always")
def _adaptive_inverse(g, st, y0, y1, y3, Tc):
    """Proposed control (14)-(23) with the adaptive backlash inverse; explicit Euler at the sample time."""
    v0, v1, v3 = _differences(st, y0, y1, y3, Tc)
    k1, k2, k3 = g[G_KAPPA1], g[G_KAPPA2], g[G_KAPPA3]
    x = v0 - k2 * y3 + k3 * y1  # (16)
    th = math.tanh(x)
    tau_d = (-k1 * x - st[S_EI_HAT] * y3 + st[S_T_HAT] * y1 + st[S_DA_HAT] * v0
             + st[S_M_HAT] * (k2 * v3 - k3 * v1) - th * st[S_D_HAT])  # (15)
    if g[G_TAU_MAX] > 0.0:
        tau_d = min(max(tau_d, -g[G_TAU_MAX]), g[G_TAU_MAX])
    if st[S_INIT] == 0.0:
        st[S_TAU_D_PREV] = tau_d
    dtau = tau_d - st[S_TAU_D_PREV]  # tau_d_dot * Tc, backward difference
    beta, bm = g[G_BETA], g[G_BM]
    alpha = st[S_ALPHA] + dtau - beta / bm * abs(dtau) * st[S_ALPHA]  # (17)
    lam = st[S_LAMBDA]
    gamma = tau_d / g[G_VARRHO] + lam * beta * alpha  # (14)
    if g[G_ADAPT] != 0.0:
        lam += Tc * (-g[G_VARRHO] / g[G_NU] * beta * x * alpha - lam)  # (18)
        if g[G_LAMBDA_MAX] > 0.0:
            lam = min(max(lam, 0.0), g[G_LAMBDA_MAX])  # projection onto [0, epsilon]
        st[S_LAMBDA] = lam
        st[S_D_HAT] += Tc * (x * th - g[G_VS1] * st[S_D_HAT])  # (19)
        st[S_T_HAT] += Tc * (-x * y1 - g[G_VS2] * st[S_T_HAT])  # (20)
        st[S_EI_HAT] += Tc * (x * y3 - g[G_VS3] * st[S_EI_HAT])  # (21)
        st[S_DA_HAT] += Tc * (-x * v0 - g[G_VS4] * st[S_DA_HAT])  # (22)
        st[S_M_HAT] += Tc * (x * (k3 * v1 - k2 * v3) - g[G_VS5] * st[S_M_HAT])  # (23)
    st[S_ALPHA] = alpha
    st[S_TAU_D_PREV] = tau_d
    st[S_X] = x
    st[S_TAU_D] = tau_d
    return gamma


@njit(cache=True, inline="always")
def _he2011(g, st, y0, y1, y3, Tc):
    """Reconstruction of [18]: u_a feedback with model terms and a sign disturbance term (README)."""
    v0, v1, v3 = _differences(st, y0, y1, y3, Tc)
    k1, k2 = g[H_K1], g[H_K2]
    ua = v0 - k1 * y3 + k2 * y1
    sgn = 0.0
    if ua > 0.0:
        sgn = 1.0
    elif ua < 0.0:
        sgn = -1.0
    u = -g[H_K] * ua + g[H_M] * (k1 * v3 - k2 * v1) + g[H_DA] * v0 - g[H_DBAR] * sgn
    st[S_X] = ua
    st[S_TAU_D] = u
    return u


@njit(cache=True, inline="always")
def _anti_saturation(g, st, y0, y1, y3, Tc):
    """Reconstruction of [60]: adaptive boundary control, saturated, with an anti-windup state xi (README)."""
    v0, v1, v3 = _differences(st, y0, y1, y3, Tc)
    k1, k2 = g[A_K1], g[A_K2]
    ua = v0 - k1 * y3 + k2 * y1
    z = ua - st[S_XI]
    th = math.tanh(z / g[A_SIGMA])
    u0 = (-g[A_K5] * z + st[S_T_HAT] * y1 - st[S_EI_HAT] * y3
          + st[S_M_HAT] * (k1 * v3 - k2 * v1) - st[S_D_HAT] * th)
    u = min(max(u0, g[A_TMIN]), g[A_TMAX])
    dtau = u - u0  # saturation error
    st[S_XI] += Tc * (-g[A_K3] * st[S_XI] + g[A_K4] * dtau / g[A_K5])
    st[S_T_HAT] += Tc * (-g[A_B1] * z * y1 - g[A_S1] * st[S_T_HAT])
    st[S_EI_HAT] += Tc * (g[A_B2] * z * y3 - g[A_S2] * st[S_EI_HAT])
    st[S_M_HAT] += Tc * (g[A_B3] * z * (k2 * v1 - k1 * v3) - g[A_S3] * st[S_M_HAT])
    st[S_D_HAT] += Tc * (g[A_B4] * z * th - g[A_S4] * st[S_D_HAT])
    st[S_X] = ua
    st[S_TAU_D] = u0
    return u


@njit(cache=True, inline="always")
def controller_update(kind, g, st, y0, y1, y3, Tc):
    """One control sample: boundary signals in, command gamma out [N]; updates the state in place.

    `kind` is a law id (registry.LAW_IDS); an id no branch handles is an error, never a silent `none`."""
    if kind == L_ADAPTIVE_INVERSE:
        gamma = _adaptive_inverse(g, st, y0, y1, y3, Tc)
    elif kind == L_HE2011:
        gamma = _he2011(g, st, y0, y1, y3, Tc)
    elif kind == L_ANTI_SAT:
        gamma = _anti_saturation(g, st, y0, y1, y3, Tc)
    elif kind == L_NONE:
        _differences(st, y0, y1, y3, Tc)
        gamma = 0.0
    else:
        raise ValueError("controller_update: unknown law id (see registry.LAW_IDS)")
    st[S_INIT] = 1.0
    st[S_GAMMA] = gamma
    return gamma
