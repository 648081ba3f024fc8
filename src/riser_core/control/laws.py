"""Compiled (numba) control laws: one sample of boundary signals in, the command gamma [N] out.

Each law reads its gain vector (layouts.GAINS[law]) and updates the controller state vector (layouts.STATE)
in place; `controller_update` dispatches on the law id of registry.LAW_IDS. The index constants below are
taken from those tables (plain integers: numba freezes them at compile time and its cache keeps working).
Time derivatives are backward differences at the control period Tc (Remark 1); the adaptive laws are
integrated with explicit Euler at Tc. No fastmath: results must not depend on inlining.
"""
from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from .. import _cache  # noqa: F401  (stale-cache guard: imports numba, before every @njit of the package)
from numba import njit

from ..tables.layouts import GAINS, STATE
from ..tables.registry import LAW_IDS

# ---- law ids (registry.LAWS order) ----
L_NONE = LAW_IDS["none"]
L_ADAPTIVE_INVERSE = LAW_IDS["adaptive_inverse"]
L_HE2011 = LAW_IDS["he2011"]
L_ANTI_SAT = LAW_IDS["anti_saturation"]
L_HIL = LAW_IDS["adaptive_inverse_hil"]

# ---- controller state (layouts.STATE) ----
S_INIT, S_GAMMA, S_X, S_TAU_D = STATE["init"], STATE["gamma"], STATE["x"], STATE["tau_d"]
S_Y0, S_Y1, S_Y3 = STATE["y0_prev"], STATE["y1_prev"], STATE["y3_prev"]
S_V0, S_V1, S_V3 = STATE["v0"], STATE["v1"], STATE["v3"]
S_ALPHA, S_LAMBDA, S_TAU_D_PREV = STATE["alpha"], STATE["lambda_hat"], STATE["tau_d_prev"]
S_D_HAT, S_T_HAT, S_EI_HAT = STATE["D_hat"], STATE["T_hat"], STATE["EI_hat"]
S_DA_HAT, S_M_HAT, S_XI = STATE["d_a_hat"], STATE["m_hat"], STATE["xi"]
S_EST_ON, S_EST_V0, S_EST_V1, S_EST_V3 = STATE["est_on"], STATE["est_v0"], STATE["est_v1"], STATE["est_v3"]
S_TAU_MEAS = STATE["tau_meas"]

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
    est: Any  # estimator.EstimatorArrays (estimator.off(): the law differences the readings)


@njit(cache=True, inline="always")
def _differences(st, y0, y1, y3, Tc):
    """Backward differences of the boundary signals (Remark 1); zero at the first sample (no history). With the
    Kalman estimator on (est_on), its rates instead (estimator.estimator_update wrote them this sample)."""
    if st[S_INIT] == 0.0:
        st[S_Y0], st[S_Y1], st[S_Y3] = y0, y1, y3
    if st[S_EST_ON] != 0.0:
        v0, v1, v3 = st[S_EST_V0], st[S_EST_V1], st[S_EST_V3]
    else:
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
    """Reconstruction of [18]: u_a feedback with model terms and a sign disturbance term (docs/model.md)."""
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
    """Reconstruction of [60]: adaptive boundary control, saturated, with an anti-windup state xi (docs/model.md)."""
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


# ---- adaptive_inverse_hil (registry: its gains and state) ----
_I = GAINS["adaptive_inverse_hil"]
I_K1, I_K2, I_K3 = _I["kappa1"], _I["kappa2"], _I["kappa3"]
I_VS1, I_VS2, I_VS3, I_VS4, I_VS5 = (_I[f"varsigma{i}"] for i in range(1, 6))
I_VSL, I_VARRHO, I_BETA, I_NU, I_BM = _I["varsigma_lambda"], _I["varrho"], _I["beta"], _I["nu"], _I["B_m"]
I_GD, I_GT, I_GEI, I_GDA, I_GM, I_GL = (_I[n] for n in ("gain_D", "gain_T", "gain_EI", "gain_d_a", "gain_m",
                                                         "gain_lambda"))
I_LMAX, I_DMAX, I_TMAX, I_EIMAX, I_DAMAX, I_MMAX = (_I[n] for n in ("lambda_max", "D_max", "T_max", "EI_max",
                                                                     "d_a_max", "m_max"))
I_TAUMAX, I_RATEMAX, I_TLAG = _I["tau_max"], _I["rate_max"], _I["time_constant"]
I_TAUFRAC, I_RATEFRAC, I_TF, I_TS, I_W = _I["tau_frac"], _I["rate_frac"], _I["t_filter"], _I["t_slope"], _I["w"]
I_HYST, I_COMP, I_TDIST = _I["hysteresis"], _I["compensate"], _I["t_dist"]
I_MNOM, I_TNOM, I_EINOM, I_DANOM = _I["m_nom"], _I["T_nom"], _I["EI_nom"], _I["d_a_nom"]
S_SAMPLES, S_Y0_PREV2 = STATE["samples"], STATE["y0_prev2"]
S_Y1C_A, S_Y1C, S_Y1C_PREV = STATE["y1c_a"], STATE["y1c"], STATE["y1c_prev"]
S_Y1F_A, S_Y1F, S_Y3F_A, S_Y3F = STATE["y1f_a"], STATE["y1f"], STATE["y3f_a"], STATE["y3f"]
S_V0_A, S_V1_A, S_V3_A = STATE["v0_a"], STATE["v1_a"], STATE["v3_a"]
S_TAU_R, S_U_D, S_SIDE, S_EXTREMUM = STATE["tau_r"], STATE["u_d"], STATE["side"], STATE["extremum"]
S_MODEL_U, S_MODEL_TAU, S_MODEL_TAU_PREV = STATE["model_u"], STATE["model_tau"], STATE["model_tau_prev"]
S_SENS_U, S_SENS, S_SENS_PREV = STATE["sens_u"], STATE["sens"], STATE["sens_prev"]
S_D_EST, S_THRUST_ERROR = STATE["d_est"], STATE["thrust_error"]


@njit(cache=True, inline="always")
def _project(v, lo, hi):
    """Projection onto [lo, hi]; a NaN (from non-finite signals) goes to lo, so an estimate never leaves its set."""
    if not v >= lo:
        return lo
    if v > hi:
        return hi
    return v


@njit(cache=True, inline="always")
def _low_pass2(st, i_a, i_b, z, a):
    """[D1] Two cascaded first-order low-passes, exact discretisation for z held over the period (a = exp(-Tc/T))."""
    st[i_a] = a * st[i_a] + (1.0 - a) * z
    st[i_b] = a * st[i_b] + (1.0 - a) * st[i_a]
    return st[i_b]


@njit(cache=True, inline="always")
def play_side(side, ext, u, h):
    """[D4] Which side of the play (17) pushes on, from the last turning point of u, with hysteresis h >= 0.

    side = +1 while u rises (ext: its running maximum), -1 while it falls (ext: its running minimum). The side
    turns only once u has come back more than h from the extremum, on either side alike; the new extremum is
    that u. (A rule on the sign of each small increment with a dead band freezes the play instead.)
    Returns (side, ext)."""
    if side > 0.0:
        if u > ext:
            return side, u
        if u < ext - h:
            return -1.0, u
        return side, ext
    if u < ext:
        return side, u
    if u > ext + h:
        return 1.0, u
    return side, ext


@njit(cache=True, inline="always")
def _hil_thruster_model(g, st, gamma, B_hat, Tc):
    """[D9] The controller's model of the actuator (actuator.py's structure with B = B_hat = lambda_hat B_m and
    the thruster limits it knows) and the sensitivity d tau_model / d B_hat carried through it: on a moving
    edge of the play +-varrho, inside the play and on the rate limit the previous value, on the saturation 0;
    the lag filters it like the thrust."""
    vr = g[I_VARRHO]
    u, su = st[S_MODEL_U], st[S_SENS_U]
    u_prev, su_prev = u, su
    if u > vr * (gamma + B_hat):
        u, su = vr * (gamma + B_hat), vr
    if u < vr * (gamma - B_hat):
        u, su = vr * (gamma - B_hat), -vr
    tm = g[I_TAUMAX]
    if tm > 0.0 and (u > tm or u < -tm):
        u, su = min(max(u, -tm), tm), 0.0
    rm = g[I_RATEMAX] * Tc
    if g[I_RATEMAX] > 0.0 and (u > u_prev + rm or u < u_prev - rm):
        u = min(max(u, u_prev - rm), u_prev + rm)
        su = su_prev
    st[S_MODEL_U], st[S_SENS_U] = u, su
    if g[I_TLAG] > 0.0:
        al = math.exp(-Tc / g[I_TLAG])
        tau = al * st[S_MODEL_TAU] + (1.0 - al) * u
        sens = al * st[S_SENS] + (1.0 - al) * su
    else:
        tau, sens = u, su
    st[S_MODEL_TAU_PREV], st[S_SENS_PREV] = st[S_MODEL_TAU], st[S_SENS]
    st[S_MODEL_TAU], st[S_SENS] = tau, sens


@njit(cache=True, inline="always")
def _adaptive_inverse_hil(g, st, y0, y1, y3, Tc):
    """Sampled-data form of the proposed control (14)-(23) for a thruster with limits; one sample -> gamma [N].

    The paper's structure is kept: x (16), tau_d (15), the adaptive inverse (17), (14), the lambda_hat law (18)
    and the adaptive laws (19)-(23). Each change is marked [Dn]; docs/adaptive_inverse_hil.md says why:
      [D1] every signal and backward difference (Remark 1) passes two cascaded low-passes (t_filter), exact.
      [D2] D_hat is a signed estimate of the slow disturbance: -D_hat in (15), not -tanh(x) D_hat.
      [D3] tau_d is limited to tau_frac tau_max and rate_frac rate_max (the thruster can follow it); D_hat is
           frozen while the limited command is held off tau_r the way its update pushes (conditional integration).
      [D4] (17) solved exactly over each sample's travel; its side from the last turning point (hysteresis).
      [D5] leakages exact (exp(-varsigma Tc)); every estimate projected onto physical bounds.
      [D7] first sample: differences 0, filters start at the measured values, side +1, tau_d,k-1 = 0.
      [D8] complementary slope: p'(w) below 1/t_slope, the quasi-static p(w)/w above (string modes out of x).
      [D9] (18'): (18)'s form with the thrust error e (vessel equation (3), nominal model) as regressor and the
           sensitivity d tau_model / d B_hat of the controller's thruster model in place of -x beta alpha / B_m.
      [D11] thruster lag: the inverse acts on u_d = tau_d + a/(1 - a) (tau_d - tau_d,k-1), a = exp(-Tc/T_l).
      [D12] estimator: kalman (est_on): p_t(w) and the rate of p'''(w) are the estimator's, not differences, and the
           thrust error of (18') is the applied thrust fed back minus the thruster model's, over the last period.
    compensate = 0: gamma = tau_d / varrho (no inverse, lambda_hat frozen): the baseline.
    """
    first = st[S_INIT] == 0.0
    w = g[I_W]
    if first:  # [D7] first sample: no history
        st[S_Y0], st[S_Y0_PREV2], st[S_Y1], st[S_Y3] = y0, y0, y1, y3
        st[S_Y1F_A], st[S_Y1F], st[S_Y3F_A], st[S_Y3F] = y1, y1, y3, y3
        st[S_SIDE] = 1.0
        st[S_Y1C_A], st[S_Y1C] = y1 - y0 / w, y1 - y0 / w
        st[S_Y1C_PREV] = y1
    # [D9] thrust error at t_k-1 from the vessel equation (3) with nominal m, T, EI, d_a:
    # m a + T p' - EI p''' + d_a p_t = tau + d. With tau held piecewise constant, the second difference over
    # [t_k-2, t_k] sees the mean of the two thrusts held there. r = d + (tau - tau_model); d_est is its slow
    # part (low-pass t_dist); e = r - d_est is the thrust error (18') uses.
    e = 0.0
    est = st[S_EST_ON] != 0.0
    if est:  # [D12] the thrust applied over [t_k-1, t_k) is measured: e = tau - tau_model directly
        e = st[S_TAU_MEAS] - st[S_MODEL_TAU] if not first else 0.0
    elif st[S_SAMPLES] >= 2.0:
        acc = (y0 - 2.0 * st[S_Y0] + st[S_Y0_PREV2]) / (Tc * Tc)
        vel = (y0 - st[S_Y0_PREV2]) / (2.0 * Tc)
        f = g[I_MNOM] * acc + g[I_TNOM] * st[S_Y1] - g[I_EINOM] * st[S_Y3] + g[I_DANOM] * vel
        r = f - 0.5 * (st[S_MODEL_TAU] + st[S_MODEL_TAU_PREV])
        e = r - st[S_D_EST]
        ad = math.exp(-Tc / g[I_TDIST])
        st[S_D_EST] = ad * st[S_D_EST] + (1.0 - ad) * r
    st[S_THRUST_ERROR] = e
    a = math.exp(-Tc / g[I_TF]) if g[I_TF] > 0.0 else 0.0
    # [D8] complementary slope: p'(w) at low frequency, p(w)/w (the quasi-static slope) above 1/t_slope, so
    # that the riser's string modes (2.4 rad/s and up) the inclinometer sees do not enter x (through
    # kappa1 kappa3 a slope of 5e-3 is 1e6 N)
    if g[I_TS] > 0.0:
        a_s = math.exp(-Tc / g[I_TS])
        y1c = y0 / w + _low_pass2(st, S_Y1C_A, S_Y1C, y1 - y0 / w, a_s)
    else:
        y1c = y1
    # [D1] filtered signals and filtered backward differences (Remark 1)
    y1f = _low_pass2(st, S_Y1F_A, S_Y1F, y1c, a)
    y3f = _low_pass2(st, S_Y3F_A, S_Y3F, y3, a)
    v0 = _low_pass2(st, S_V0_A, S_V0, st[S_EST_V0] if est else (y0 - st[S_Y0]) / Tc, a)  # [D12]
    v1 = _low_pass2(st, S_V1_A, S_V1, (y1c - st[S_Y1C_PREV]) / Tc, a)
    v3 = _low_pass2(st, S_V3_A, S_V3, st[S_EST_V3] if est else (y3 - st[S_Y3]) / Tc, a)
    st[S_Y1C_PREV] = y1c
    st[S_Y0_PREV2] = st[S_Y0]
    st[S_Y0], st[S_Y1], st[S_Y3] = y0, y1, y3
    k1, k2, k3 = g[I_K1], g[I_K2], g[I_K3]
    x = v0 - k2 * y3f + k3 * y1f  # (16)
    tau_r = (-k1 * x - st[S_EI_HAT] * y3f + st[S_T_HAT] * y1f + st[S_DA_HAT] * v0
             + st[S_M_HAT] * (k2 * v3 - k3 * v1) - st[S_D_HAT])  # (15), D_hat signed [D2]
    # [D3] the command stays within what the thruster can deliver: rate, then magnitude (each if known)
    prev = 0.0 if first else st[S_TAU_D]
    tau_d = tau_r
    if g[I_RATEMAX] > 0.0:
        rstep = g[I_RATEFRAC] * g[I_RATEMAX] * Tc
        tau_d = min(max(tau_d, prev - rstep), prev + rstep)
    if g[I_TAUMAX] > 0.0:
        tmax = g[I_TAUFRAC] * g[I_TAUMAX]
        tau_d = min(max(tau_d, -tmax), tmax)
    # conditional integration of D_hat: frozen while the limited command is held off tau_r in the direction
    # the integration would push it further
    dD = Tc * g[I_GD] * x
    if (tau_r < tau_d and dD > 0.0) or (tau_r > tau_d and dD < 0.0):
        dD = 0.0
    comp = g[I_COMP] != 0.0
    # [D11] thruster lag: the set-point u_d the lag turns into tau_d (exact inverse of the discrete lag along
    # the desired path), within the thrust limit
    u_prev = 0.0 if first else st[S_U_D]
    u_d = tau_d
    if comp and g[I_TLAG] > 0.0:
        al = math.exp(-Tc / g[I_TLAG])
        u_d = tau_d + al / (1.0 - al) * (tau_d - prev)
        if g[I_TAUMAX] > 0.0:
            u_d = min(max(u_d, -g[I_TAUMAX]), g[I_TAUMAX])
    st[S_U_D] = u_d
    # [D4] the side of the play from the last turning point of u_d (hysteresis h: an increment-sign rule with
    # a dead band freezes the play), and (17) solved exactly over the travel |u_d - u_d,k-1| (explicit Euler
    # overshoots once the travel exceeds B_m / beta)
    side, ext = play_side(st[S_SIDE], u_d if first else st[S_EXTREMUM], u_d, g[I_HYST])
    A = g[I_BM] / g[I_BETA]
    alpha = side * A + (st[S_ALPHA] - side * A) * math.exp(-abs(u_d - u_prev) / A)  # (17)
    if comp:
        gamma = u_d / g[I_VARRHO] + st[S_LAMBDA] * g[I_BETA] * alpha  # (14)
        # (18') [D9]: (18) with the thrust error e in place of x and the model sensitivity d tau_model / d B_hat
        # in place of beta alpha / B_m: a gradient law on the mismatch (11)-(12), e ~ (lambda - lambda_hat) B_m sens
        sens = st[S_SENS] if est else 0.5 * (st[S_SENS] + st[S_SENS_PREV])
        lam = (math.exp(-g[I_VSL] * Tc) * st[S_LAMBDA]
               + Tc * g[I_GL] * g[I_VARRHO] / g[I_NU] * g[I_BM] * e * sens)
        st[S_LAMBDA] = _project(lam, 0.0, g[I_LMAX])
    else:
        gamma = tau_d / g[I_VARRHO]  # the baseline: no inverse
    _hil_thruster_model(g, st, gamma, st[S_LAMBDA] * g[I_BM], Tc)
    # [D5] adaptive laws (19)-(23): exact leakage, projection onto physical bounds
    st[S_D_HAT] = _project(math.exp(-g[I_VS1] * Tc) * st[S_D_HAT] + dD, -g[I_DMAX], g[I_DMAX])  # (19)
    st[S_T_HAT] = _project(math.exp(-g[I_VS2] * Tc) * st[S_T_HAT] + Tc * g[I_GT] * (-x * y1f),
                           0.0, g[I_TMAX])  # (20)
    st[S_EI_HAT] = _project(math.exp(-g[I_VS3] * Tc) * st[S_EI_HAT] + Tc * g[I_GEI] * (x * y3f),
                            0.0, g[I_EIMAX])  # (21)
    st[S_DA_HAT] = _project(math.exp(-g[I_VS4] * Tc) * st[S_DA_HAT] + Tc * g[I_GDA] * (-x * v0),
                            0.0, g[I_DAMAX])  # (22)
    st[S_M_HAT] = _project(math.exp(-g[I_VS5] * Tc) * st[S_M_HAT] + Tc * g[I_GM] * x * (k3 * v1 - k2 * v3),
                           0.0, g[I_MMAX])  # (23)
    st[S_X], st[S_TAU_R], st[S_TAU_D], st[S_ALPHA] = x, tau_r, tau_d, alpha
    st[S_SIDE], st[S_EXTREMUM] = side, ext
    st[S_SAMPLES] = min(st[S_SAMPLES] + 1.0, 2.0)
    return gamma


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
    elif kind == L_HIL:
        gamma = _adaptive_inverse_hil(g, st, y0, y1, y3, Tc)
    elif kind == L_NONE:
        _differences(st, y0, y1, y3, Tc)
        gamma = 0.0
    else:
        raise ValueError("controller_update: unknown law id (see registry.LAW_IDS)")
    st[S_INIT] = 1.0
    st[S_GAMMA] = gamma
    return gamma
