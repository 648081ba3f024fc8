"""A steady-state Kalman filter of the nominal riser-vessel: boundary readings and applied thrust in, the
boundary signals, their rates and the whole riser profile out.

Model (docs/sensors.md derives and motivates each choice). The FD model of fd.py (N segments) with the
controller's NOMINAL parameters (riser.* with the vessel mass, tension, bending stiffness and vessel damping of
adaptive_inverse_hil.m_nom, T_nom, EI_nom, d_a_nom), x' = A x + b (tau + d), is written in its real modal basis
x = V xi (exact.py's construction: a 2x2 block [[sigma, omega], [-omega, sigma]] per mode); the lowest
`estimator.modes` modes are kept (0 = all N). The unknown vessel force d (the disturbance, and whatever the
nominal model misses at the vessel) is a random walk of intensity q_d [N^2/s]. With the thrust held over a
control period Tc (zero-order hold, the applied thrust fed back) the augmented state z = (xi, d) obeys exactly

    z_{k+1} = Phi z_k + Gamma tau_k + w_k,      Phi, Gamma = Van Loan expm of [[Lam, W b, W b], [0, 0, 0], [0, 0, 0]]
    y_k     = C z_k + v_k,                        y = (p(w), p'(w), p'''(w)) as the FD vessel equation uses them

with Q = diag(q_d Tc on d) + (velocity noise q_v per sample on every node, mapped into the modal coordinates)
and R = diag(std_i^2) of the sensor specs (std^2 + resolution^2 / 12, floored). The filter is the predictor-
corrector z-_k = Phi z+_{k-1} + Gamma tau_{k-1}, z+_k = z-_k + L (y_k - C z-_k) with the steady-state gain
L = P C^T (C P C^T + R)^-1, P the stabilising solution of the filter Riccati equation, computed here by the
structure-preserving doubling algorithm (Chu et al. 2004; the tests check it against scipy's DARE solver).

Tuning from the specs, not by trial: R is the sensor specification; q_d is set by the disturbance bandwidth
omega_b (estimator.bandwidth, default the highest frequency of d(t)): for a force random walk acting on the
top mass m_top and a position reading of variance r per sample, the filter's poles form a third-order
Butterworth pattern of radius (q_d / (m_top^2 r Tc))^(1/6), so q_d = omega_b^6 m_top^2 r Tc puts them there.

Slow and late sensors (sensors.<channel>.period, latency): a channel corrects the estimate only at its update
instants, and its reading, taken D samples earlier, is compared with the filter's prediction of that sample (a
ring of past predicted readings); the gains are then those of the periodic steady-state filter over the
hyper-period H = lcm of the update periods (one gain per phase k mod H). Robustness: a reading that is not
finite is left out of the correction (its innovation is 0); a non-finite thrust is replaced by the previous one
(the plant's input guard). The first sample initialises the
state to the static shape that matches p(w) at rest, with d = 0.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

from .. import _cache  # noqa: F401  (stale-cache guard: imports numba, before every @njit of the package)
from numba import njit

from ..errors import ConfigError
from ..plant.fd import Grid, Riser, lumped_damping, lumped_mass, stiffness_matrix
from ..plant.sensors import C_LATENCY, C_PERIOD, Sensors
from ..tables.layouts import STATE

ESTIMATORS = ("differences", "kalman")
N_OUT = 6  # p(w), p_t(w), p'(w), p_t'(w), p'''(w), p_t'''(w)
S_EST_ON, S_EST_V0, S_EST_V1, S_EST_V3 = STATE["est_on"], STATE["est_v0"], STATE["est_v1"], STATE["est_v3"]
S_TAU_MEAS, S_EST_D = STATE["tau_meas"], STATE["est_d"]


class EstimatorArrays(NamedTuple):
    """The filter as the compiled loops see it (Estimator.arrays); z, ring, last, flags and zlog change in place."""

    on: np.ndarray  # (1,) int64: 0 = no estimator (the law differences the readings)
    Phi: np.ndarray  # (n, n) transition over one control period
    Gam: np.ndarray  # (n,) thrust input over one period
    C: np.ndarray  # (3, n) the readings
    L: np.ndarray  # (H, n, 3) steady-state (periodic) gain per phase k mod H of the sensors' update pattern
    timing: np.ndarray  # (3, 2) int64: per channel the update period P and the latency D [samples]
    Out: np.ndarray  # (N_OUT, n) the boundary signals and their rates
    init: np.ndarray  # (n,) the state at rest in the static shape with p(w) = 1 m
    z: np.ndarray  # (n,) the estimate
    work: np.ndarray  # (n,) scratch
    ring: np.ndarray  # (3, R) predicted readings C z- of the last R samples (a late reading is compared to its own)
    last: np.ndarray  # (1,) the thrust applied last
    flags: np.ndarray  # (2,) int64: 1 once started; the sample counter k
    zlog: np.ndarray  # (rows, n): z at the output rows of a headless run (0 rows: not logged)


def off() -> EstimatorArrays:
    """An estimator that does nothing (estimator: differences)."""
    e = np.zeros((0, 0))
    return EstimatorArrays(np.zeros(1, dtype=np.int64), e, np.zeros(0), np.zeros((3, 0)), np.zeros((1, 0, 3)),
                           np.ones((3, 2), dtype=np.int64), np.zeros((N_OUT, 0)), np.zeros(0), np.zeros(0),
                           np.zeros(0), np.zeros((3, 1)), np.zeros(1), np.zeros(2, dtype=np.int64), np.zeros((0, 0)))


# ---- the kernels ----
@njit(cache=True, inline="always")
def _predict(ea, tau):
    """z <- Phi z + Gam tau (tau non-finite: the thrust applied last stays, as the plant holds it)."""
    if not math.isfinite(tau):
        tau = ea.last[0]
    ea.last[0] = tau
    z, y = ea.z, ea.work
    n = z.shape[0]
    for i in range(n):
        acc = ea.Gam[i] * tau
        for j in range(n):
            acc += ea.Phi[i, j] * z[j]
        y[i] = acc
    for i in range(n):
        z[i] = y[i]
    ea.flags[1] += 1
    return tau


@njit(cache=True, inline="always")
def _innovation(ea, c, k, y):
    """Reading y of channel c at sample k minus the predicted reading of the sample it was taken at (the
    channel's latency back), if it is a new reading (its update instant) and finite; else 0 (no information)."""
    R = ea.ring.shape[1]
    pred = 0.0
    for j in range(ea.z.shape[0]):
        pred += ea.C[c, j] * ea.z[j]
    ea.ring[c, k % R] = pred
    P, D = ea.timing[c, 0], ea.timing[c, 1]
    if k < D or (k - D) % P != 0 or not math.isfinite(y):
        return 0.0
    return y - ea.ring[c, (k - D) % R]


@njit(cache=True)
def estimator_update(ea, st, y0, y1, y3, tau):
    """One control sample: readings (p(w), p'(w), p'''(w)) and the thrust applied over the last period in;
    the estimated (p(w), p'(w), p'''(w)) out, their rates (and the thrust, the force estimate) into the
    controller state st (est_v0, est_v1, est_v3, tau_meas, est_d). Unchanged readings when the estimator is off."""
    if ea.on[0] == 0:
        return y0, y1, y3
    z = ea.z
    n = z.shape[0]
    if ea.flags[0] == 0:
        a = y0 if math.isfinite(y0) else 0.0
        for i in range(n):
            z[i] = ea.init[i] * a
        ea.last[0] = 0.0
        tau = 0.0
        ea.flags[0] = 1
        ea.flags[1] = 0
    else:
        tau = _predict(ea, tau)
    k = ea.flags[1]
    nu0 = _innovation(ea, 0, k, y0)
    nu1 = _innovation(ea, 1, k, y1)
    nu3 = _innovation(ea, 2, k, y3)
    ph = k % ea.L.shape[0]
    for i in range(n):
        z[i] += ea.L[ph, i, 0] * nu0 + ea.L[ph, i, 1] * nu1 + ea.L[ph, i, 2] * nu3
    o0 = 0.0
    o1 = 0.0
    o2 = 0.0
    o3 = 0.0
    o4 = 0.0
    o5 = 0.0
    for j in range(n):
        zj = z[j]
        o0 += ea.Out[0, j] * zj
        o1 += ea.Out[1, j] * zj
        o2 += ea.Out[2, j] * zj
        o3 += ea.Out[3, j] * zj
        o4 += ea.Out[4, j] * zj
        o5 += ea.Out[5, j] * zj
    st[S_EST_ON] = 1.0
    st[S_EST_V0], st[S_EST_V1], st[S_EST_V3] = o1, o3, o5
    st[S_TAU_MEAS] = tau
    st[S_EST_D] = z[n - 1]
    return o0, o2, o4


@njit(cache=True)
def estimator_predict(ea, tau):
    """A control sample without readings (the input guard held them out): the prediction alone."""
    if ea.on[0] != 0 and ea.flags[0] != 0:
        _predict(ea, tau)
        k = ea.flags[1]
        for c in range(3):  # its predicted readings, for readings that arrive late
            _innovation(ea, c, k, np.nan)


@njit(cache=True, inline="always")
def log_estimate(ea, row):
    """Keep z at output row `row` (headless runs: the profile estimate is reconstructed from it)."""
    if ea.zlog.shape[0] > row:
        for i in range(ea.z.shape[0]):
            ea.zlog[row, i] = ea.z[i]


# ---- design ----
def riccati_doubling(A: np.ndarray, G: np.ndarray, H: np.ndarray, tol: float = 1e-13, max_iter: int = 200) -> np.ndarray:
    """The stabilising solution X of the DARE X = A^T X A - A^T X B (R + B^T X B)^-1 B^T X A + Q, written
    X = H + A^T X (I + G X)^-1 A with G = B R^-1 B^T, H = Q, by the structure-preserving doubling algorithm
    (A_k+1 = A_k (I + G_k H_k)^-1 A_k, G_k+1 = G_k + A_k (I + G_k H_k)^-1 G_k A_k^T, H_k+1 = H_k + A_k^T H_k
    (I + G_k H_k)^-1 A_k; H_k -> X quadratically)."""
    n = A.shape[0]
    Ak, Gk, Hk = A.copy(), G.copy(), H.copy()
    eye = np.eye(n)
    for _ in range(max_iter):
        M = eye + Gk @ Hk
        MA = np.linalg.solve(M, Ak)  # (I + G H)^-1 A
        MG = np.linalg.solve(M, Gk)  # (I + G H)^-1 G
        H_next = Hk + Ak.T @ Hk @ MA
        G_next = Gk + Ak @ MG @ Ak.T
        Ak = Ak @ MA
        H_next = 0.5 * (H_next + H_next.T)
        G_next = 0.5 * (G_next + G_next.T)
        done = bool(np.linalg.norm(H_next - Hk, 1) <= tol * max(1.0, float(np.linalg.norm(H_next, 1))))
        Hk, Gk = H_next, G_next
        if done:
            return Hk
    raise ConfigError("estimator: the filter Riccati equation did not converge (an unobservable, undamped mode?)")


def kalman_gain(Phi: np.ndarray, C: np.ndarray, Q: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(L, P): the steady-state predictor covariance P = Phi (P - P C^T (C P C^T + R)^-1 C P) Phi^T + Q and the
    corrector gain L = P C^T (C P C^T + R)^-1 (the filter DARE in its dual form, solved by doubling)."""
    P = riccati_doubling(Phi.T, C.T @ np.linalg.solve(R, C), Q)
    S = C @ P @ C.T + R
    return np.linalg.solve(S, C @ P).T, P


def periodic_gains(Phi: np.ndarray, C: np.ndarray, Q: np.ndarray, R: np.ndarray, masks: np.ndarray,
                   P0: np.ndarray, tol: float = 1e-9, max_periods: int = 5000) -> np.ndarray:
    """(H, n, 3) gains of the periodic steady-state filter when channel c has a new reading only at the phases h
    with masks[h, c] (sample-and-hold sensors, H the hyper-period): the time-varying Riccati recursion
    P+ = P - K C_h P, K = P C_h^T (C_h P C_h^T + R_h)^-1, P <- Phi P+ Phi^T + Q iterated over hyper-periods
    from P0 until the gains repeat (a periodic filter converges to its periodic solution from any P0 >= 0)."""
    H, n = masks.shape[0], Phi.shape[0]
    P = P0.copy()
    prev = None
    for _ in range(max_periods):
        gains = np.zeros((H, n, 3))
        for h in range(H):
            m = masks[h]
            if m.any():
                Cm = C[m]
                K = np.linalg.solve(Cm @ P @ Cm.T + R[np.ix_(m, m)], Cm @ P).T
                gains[h][:, m] = K
                P = P - K @ Cm @ P
            P = Phi @ P @ Phi.T + Q
            P = 0.5 * (P + P.T)
        if prev is not None and np.max(np.abs(gains - prev)) <= tol * np.max(np.abs(gains)):
            return gains
        prev = gains
    raise ConfigError("estimator: the periodic filter Riccati recursion did not converge")


def estimator_name(params: Mapping[str, Any], controller: str) -> str:
    """`<controller>.estimator`, checked (differences when the controller's group has no such key)."""
    name = str(params.get(f"{controller}.estimator", "differences"))
    if name not in ESTIMATORS:
        raise ConfigError(f"{controller}.estimator: unknown estimator '{name}'; allowed: {', '.join(ESTIMATORS)}")
    return name


def nominal_riser(params: Mapping[str, Any]) -> Riser:
    """The controller's nominal model: riser.* with adaptive_inverse_hil's nominal m, T, EI and d_a."""
    r = Riser.from_params(dict(params))
    g = "adaptive_inverse_hil."
    return Riser(EI=float(params[g + "EI_nom"]), T=float(params[g + "T_nom"]), rho=r.rho, c=r.c, w=r.w,
                 m=float(params[g + "m_nom"]), d_a=float(params[g + "d_a_nom"]))


def _real_modes(A: np.ndarray, modes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(V, Lam, W): the `modes` lowest modes of A in real block form (0 = all); W = the rows of V^-1 for them."""
    from scipy.linalg import eig  # here: a controller without the estimator does not import scipy (0.15 s a process)

    lam, vec = eig(A)
    order = np.argsort(np.abs(lam))
    cols: list[np.ndarray] = []
    blocks: list[np.ndarray] = []
    picked: list[int] = []
    used = np.zeros(lam.shape[0], dtype=bool)
    for i in order:
        if used[i]:
            continue
        used[i] = True
        if abs(lam[i].imag) > 1e-12 * max(1.0, abs(lam[i])):
            j = int(np.argmin(np.where(used, np.inf, np.abs(lam - np.conj(lam[i])))))
            used[j] = True
            li, vi = (lam[i], vec[:, i]) if lam[i].imag > 0 else (lam[j], vec[:, j])
            cols += [vi.real, vi.imag]
            blocks.append(np.array([[li.real, li.imag], [-li.imag, li.real]]))
        else:
            cols.append(vec[:, i].real)
            blocks.append(np.array([[lam[i].real]]))
        picked.append(len(cols))
    n_all = len(blocks)
    keep = n_all if modes <= 0 else min(modes, n_all)
    V_all = np.array(cols).T
    W_all = np.linalg.inv(V_all)
    width = picked[keep - 1]
    Lam = np.zeros((width, width))
    at = 0
    for b in blocks[:keep]:
        k = b.shape[0]
        Lam[at:at + k, at:at + k] = b
        at += k
    return V_all[:, :width], Lam, W_all[:width]


class Estimator:
    """The Kalman filter of a controller whose `<controller>.estimator` is kalman, for control period `period`."""

    def __init__(self, params: Mapping[str, Any], period: float, controller: str) -> None:
        self.name = estimator_name(params, controller)
        self.period = float(period)
        if self.name != "kalman":
            self.arrays = off()
            return
        riser = nominal_riser(params)
        grid = Grid.make(riser, int(params["grid.segments"]))
        N, dx, Tc = grid.N, grid.dx, self.period
        self.grid = grid
        Mv = lumped_mass(riser, grid)
        K = stiffness_matrix(riser, grid)
        A = np.zeros((2 * N, 2 * N))
        A[:N, N:] = np.eye(N)
        A[N:, :N] = -K / Mv[:, None]
        A[N:, N:] = -np.diag(lumped_damping(riser, grid) / Mv)
        b = np.zeros(2 * N)
        b[2 * N - 1] = 1.0 / Mv[-1]
        modes = int(params["estimator.modes"])
        if modes < 0:
            raise ConfigError(f"estimator.modes must be >= 0 (0 = all {N}), got {modes}")
        V, Lam, W = _real_modes(A, modes)
        self.V = V
        m = Lam.shape[0]
        n = m + 1  # + the force state d
        F = np.zeros((n + 1, n + 1))  # [[Lam, Wb, Wb], [0 ...]]: states (xi, d), input tau
        F[:m, :m] = Lam
        F[:m, m] = W @ b
        F[:m, n] = W @ b
        from scipy.linalg import expm

        E = expm(F * Tc)
        Phi, Gam = E[:n, :n], E[:n, n].copy()
        # the readings and outputs on the nodes' rows of V (p_i = V[i-1] xi, v_i = V[N+i-1] xi)
        def rows(r0: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            pN, pN1, pN2 = V[r0 + N - 1], V[r0 + N - 2], V[r0 + N - 3]
            return pN, (pN - pN1) / dx, -(pN2 - 2.0 * pN1 + pN) / dx ** 3

        def aug(v: np.ndarray) -> np.ndarray:
            return np.concatenate((v, [0.0]))

        p0, p1, p3 = rows(0)
        v0, v1, v3 = rows(N)
        C = np.array([aug(p0), aug(p1), aug(p3)])
        Out = np.array([aug(p0), aug(v0), aug(p1), aug(v1), aug(p3), aug(v3)])
        # measurement noise: the sensor specs (or estimator.std_*), floored
        spec = Sensors(params, Tc).variances()
        floor = np.array([float(v) for v in params["estimator.std_floor"]], dtype=float)
        if floor.shape != (3,) or not np.all(floor > 0.0):
            raise ConfigError(f"estimator.std_floor must be three numbers > 0 (displacement, slope, shear), got "
                              f"{params['estimator.std_floor']!r}")
        own = np.array([float(params[f"estimator.std_{c}"]) for c in ("displacement", "slope", "shear")])
        if np.any(own < 0.0):
            raise ConfigError(f"estimator.std_displacement, std_slope, std_shear must be >= 0, got {own.tolist()}")
        std = np.where(own > 0.0, own, np.sqrt(spec))
        std = np.maximum(std, floor)
        R = np.diag(std ** 2)
        # process noise: d a random walk (q_d), velocity noise q_v per sample on every node
        wb = float(params["estimator.bandwidth"])
        if wb < 0.0:
            raise ConfigError(f"estimator.bandwidth must be >= 0 (0 = the highest d(t) frequency), got {wb:g}")
        if wb == 0.0:
            om = [float(o) for o in params["disturbance.omegas"]]
            wb = max(om) if om else 1.0
        self.bandwidth = wb
        self.q_d = wb ** 6 * Mv[-1] ** 2 * std[0] ** 2 * Tc
        q_v = float(params["estimator.q_v"])
        if q_v < 0.0:
            raise ConfigError(f"estimator.q_v must be >= 0, got {q_v:g}")
        Q = np.zeros((n, n))
        Wv = W[:, N:]
        Q[:m, :m] = q_v * (Wv @ Wv.T)
        Q[m, m] = self.q_d * Tc
        # scaled design (measurements whitened, d in units of its per-sample increment) for conditioning
        s = np.ones(n)
        s[m] = math.sqrt(self.q_d * Tc)
        Cs = (C * s[None, :]) / std[:, None]
        Phis = Phi * s[None, :] / s[:, None]
        Qs = Q / np.outer(s, s)
        Ls, Ps = kalman_gain(Phis, Cs, Qs, np.eye(3))
        L = Ls * s[:, None] / std[None, :]
        self.P = Ps * np.outer(s, s)
        self.Phi, self.Gam, self.C, self.Q, self.R, self.L = Phi, Gam, C, Q, R, L
        # the sensors' update periods and latencies (sensors.*): a channel corrects the estimate only when it has
        # a new reading, compared with the prediction of the sample it was taken at; the gains are then the
        # periodic filter's over the hyper-period H (H = 1 when every channel updates every sample)
        sensors = Sensors(params, Tc)
        timing = np.ones((3, 2), dtype=np.int64)
        timing[:, 1] = 0
        if sensors.enabled:
            timing[:, 0] = sensors.table[:, C_PERIOD].astype(np.int64)
            timing[:, 1] = sensors.table[:, C_LATENCY].astype(np.int64)
        H = int(np.lcm.reduce(timing[:, 0]))
        masks = np.array([[(h - timing[c, 1]) % timing[c, 0] == 0 for c in range(3)] for h in range(H)])
        if H == 1 and masks.all():
            gains = L[None, :, :]
        else:
            Lp = periodic_gains(Phis, Cs, Qs, np.eye(3), masks, Ps)
            gains = Lp * s[None, :, None] / std[None, None, :]
        self.gains, self.timing = gains, timing
        # the state at rest in the static shape under a top force, scaled to p(w) = 1 m
        ps = np.linalg.solve(K, np.eye(N)[:, -1])
        x0 = np.concatenate((ps / ps[-1], np.zeros(N)))
        init = np.concatenate((W @ x0, [0.0]))
        self.profile_rows = np.vstack((np.zeros((1, n)), np.hstack((V[:N], np.zeros((N, 1))))))  # p_0..p_N
        ring = np.zeros((3, int(timing[:, 1].max()) + 1))
        # C-contiguous matrices only: a view's layout ('A') is another numba type, a second compilation of the
        # fused loops for every run with the filter on (tests/core/test_compile_all.py)
        contiguous = np.ascontiguousarray
        self.arrays = EstimatorArrays(np.ones(1, dtype=np.int64), contiguous(Phi), Gam, C, contiguous(gains), timing,
                                      contiguous(Out), init, np.zeros(n), np.zeros(n), ring, np.zeros(1),
                                      np.zeros(2, dtype=np.int64), np.zeros((0, n)))

    @property
    def on(self) -> bool:
        return self.name == "kalman"

    def profile(self, z: np.ndarray | None = None) -> np.ndarray:
        """The estimated profile p(s_i) on nodes 0..N [m] from z (default: the current estimate); rows of z
        give rows of profiles."""
        zz = self.arrays.z if z is None else z
        return zz @ self.profile_rows.T

    def log_rows(self, rows: int) -> None:
        """Keep the estimate at `rows` output rows of a headless run (EstimatorArrays.zlog)."""
        if self.on:
            self.arrays = self.arrays._replace(zlog=np.full((rows, self.arrays.z.shape[0]), np.nan))

    def summary(self) -> dict[str, Any]:
        if not self.on:
            return {"name": self.name}
        return {"name": self.name, "states": int(self.arrays.z.shape[0]), "bandwidth": self.bandwidth,
                "q_d": self.q_d, "measurement_std": np.sqrt(np.diag(self.R)).tolist(),
                "hyper_period": int(self.gains.shape[0]), "spectral_radius": self.spectral_radius()}

    def spectral_radius(self) -> float:
        """Of the estimation error's transition over one hyper-period, prod_h (I - L_h C) Phi (< 1: stable)."""
        n = self.Phi.shape[0]
        M = np.eye(n)
        for h in range(self.gains.shape[0]):
            M = (np.eye(n) - self.gains[h] @ self.C) @ self.Phi @ M
        return float(np.max(np.abs(np.linalg.eigvals(M))) ** (1.0 / self.gains.shape[0]))
