"""Exact sampled-data integrator: the semi-discrete FD plant advanced by its transition matrix.

Over each control period [t_k, t_k + Tc) the thrust tau_k is held, so the semi-discrete model that fd.py
discretises in time (the same N-node riser with the vessel node, docs/model_notes.md "Discretisation")

    M p'' + C p' + K p = b (tau + d(t)) + F u(t)|u(t)|          (1)-(3), unknowns p_1..p_N

is a linear time-invariant system x' = A x + B tau + c + E q(t) with x = (p, v), whose forcing is a constant
plus sinusoids q(t) = (sin w_j t, cos w_j t): d(t) of Section IV and the Morison current load
f(s,t) = shape(s) u|u| with u = 1 + a sin(Omega t), which for |a| <= 1 is u^2 = 1 + a^2/2 + 2a sin(Omega t)
- a^2/2 cos(2 Omega t) (|a| > 1 is refused: u|u| is then no finite sum of sinusoids). The sinusoids are an
exosystem q' = S q; it is entered exactly by splitting off the periodic response x_p(t) = x_c + sum_j
Re(Z_j e^{i w_j t}), (i w_j - A) Z_j = F_j, A x_c = -c, so that the deviation e = x - x_p obeys e' = A e + B tau.
In the real modal basis of A (x = x_p + V xi, Lambda = V^-1 A V block diagonal) one period with tau held is

    xi_{k+1} = T xi_k + gamma tau_k,   T = expm(Lambda Tc),   gamma = int_0^Tc expm(Lambda s) ds V^-1 B

both from one matrix exponential of the augmented matrix [[Lambda, V^-1 B], [0, 0]] (Van Loan; scipy expm,
once per scenario). No approximation in time: T = V^-1 expm(A Tc) V is the transition matrix Phi, gamma the
input integral Gamma. T is tridiagonal (2x2 blocks), so a sample costs O(N): a tridiagonal product, the three
sensor nodes (V's rows plus x_p(t_k), evaluated from t_k itself, never propagated, so a run gives the same
numbers whether split into chunks or driven one sample at a time) and, at trace rows, the whole profile.

fd.py's central-difference scheme is not exactly this ODE: it lets a thrust step act half an FD step early
(the force of step n acts over [t_n - dt/2, t_n + dt/2)); docs/exact_integrator.md derives and
measures the difference (about 1e-5 m in p(w,t) at dt = 2e-5, halving with dt).

Metrics are accumulated at the control samples (fd: every FD step, max over s every 16 steps): the tip's
maximum and the settle time over the samples t_k, max over s of |p| every MAX_P_EVERY samples, the RMS and
int tau^2 by the rectangle rule over Tc. The fused loop of this plant (runs/loops.simulate_exact) mirrors the FD
one (same arguments, same trace rows and field), so the Result, trace.csv and the metrics have the same format
for both integrators; ExactPlant and the FD Plant both satisfy plant/protocol.PlantLike.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .. import _cache  # noqa: F401  (stale-cache guard: imports numba, before every @njit of the package)
from numba import njit

from ..errors import ConfigError
from .fd import Grid, Riser, initial_shape, lumped_damping, lumped_mass, stiffness_matrix
from .fd_kernels import boundary_signals
from ..tables.layouts import METRICS
from .loads import CurrentLoad, VesselDisturbance
from .fd_plant import new_track

INTEGRATORS = ("fd", "exact")

M_MAX_P, M_MAX_TIP, M_LAST_OUT = METRICS["max_abs_p"], METRICS["max_abs_p_tip"], METRICS["last_out_of_band"]
M_BAND, M_RMS_T0, M_RMS_SUM, M_RMS_TIME = METRICS["band"], METRICS["rms_t0"], METRICS["rms_sum"], METRICS["rms_time"]
M_TAU2, M_MAX_TAU, M_MAX_GAMMA = METRICS["int_tau2"], METRICS["max_abs_tau"], METRICS["max_abs_gamma"]

# scalars of ExactArrays.scal
X_DT, X_DX, X_D_MEAN, X_H, X_H_REM, X_N_CTRL, X_N_REM = range(7)


def integrator_of(params: dict) -> str:
    """`grid.integrator`, checked: fd (central differences at grid.dt, the reference) or exact."""
    name = str(params["grid.integrator"])
    if name not in INTEGRATORS:
        raise ConfigError(f"grid.integrator: unknown integrator '{name}'; allowed: {', '.join(INTEGRATORS)}")
    return name


@dataclass(frozen=True)
class Forcing:
    """The forcing of the first-order system x = (p_1..p_N, v_1..v_N): x' = A x + B tau + c + E q(t).

    q(t) = (sin w_0 t, cos w_0 t, sin w_1 t, cos w_1 t, ...); the columns of E hold each sinusoid's amplitude
    and phase, c the constant parts (d's mean, the current's mean u^2)."""

    A: np.ndarray  # (2N, 2N)
    B: np.ndarray  # (2N,) a unit thrust at the vessel node
    c: np.ndarray  # (2N,)
    E: np.ndarray  # (2N, 2J)
    omegas: np.ndarray  # (J,) [rad/s]


def system_matrix(riser: Riser, grid: Grid) -> np.ndarray:
    """A = [[0, I], [-M^-1 K, -M^-1 C]] of the FD model's unknowns (fd.py: lumped M, C and the stiffness K)."""
    N = grid.N
    Minv = 1.0 / lumped_mass(riser, grid)
    A = np.zeros((2 * N, 2 * N))
    A[:N, N:] = np.eye(N)
    A[N:, :N] = -Minv[:, None] * stiffness_matrix(riser, grid)
    A[N:, N:] = -np.diag(Minv * lumped_damping(riser, grid))
    return A


def forcing(riser: Riser, grid: Grid, dist: VesselDisturbance, load: CurrentLoad) -> Forcing:
    """The system matrix and its inputs; a current whose u(t) changes sign (|a| > 1) is refused: u|u| is then
    no finite sum of sinusoids."""
    N = grid.N
    Minv = 1.0 / lumped_mass(riser, grid)
    b = np.zeros(2 * N)
    b[2 * N - 1] = Minv[-1]  # thrust and d(t) act on the vessel node (3)
    F = np.zeros(2 * N)  # nodal forces of f(s,t) per unit modulation: f_i dx inside, f_N dx/2 at the vessel
    if load.active:
        nodal = load.shape[1:] * grid.dx
        nodal[-1] *= 0.5
        F[N:] = Minv * nodal
    cols: list[np.ndarray] = []
    omegas: list[float] = []
    for a, w, ph in zip(dist.amplitudes, dist.omegas, dist.phases):  # a sin(w t + ph) = a cos ph sin wt + a sin ph cos wt
        omegas.append(float(w))
        cols += [a * math.cos(ph) * b, a * math.sin(ph) * b]
    c = dist.mean * b
    if load.active:
        a, W = float(load.variation_amplitude), float(load.variation_omega)
        if abs(a) > 1.0:
            raise ConfigError(f"grid.integrator=exact: current.variation_amplitude must be in [-1, 1] (u(t) then keeps "
                              f"its sign and u|u| is a sum of sinusoids), got {a:g}; use grid.integrator=fd")
        c = c + (1.0 + 0.5 * a * a) * F
        if a != 0.0:
            omegas += [W, 2.0 * W]
            cols += [2.0 * a * F, 0.0 * F, 0.0 * F, -0.5 * a * a * F]
    E = np.array(cols).T if cols else np.zeros((2 * N, 0))
    return Forcing(system_matrix(riser, grid), b, c, E, np.array(omegas, dtype=float))


MAX_P_EVERY = 8  # max over s of |p| is taken every this many control samples (the tip at every sample)
RESONANCE_TOL = 1e-9  # |i w_j - lambda| / max |lambda| below this: a forcing at a natural frequency (refused)
COND_MAX = 1e8  # condition number of the modal basis above which the exact integrator refuses the model


@dataclass(frozen=True)
class Modal:
    """The held-thrust system in real modal coordinates, with the forcing's periodic response split off.

    x = x_p(t) + V xi, where x_p is the periodic (steady) response to c + E q(t) and V the real modal basis of A
    (scipy cdf2rdf: a 2x2 block [[sigma, omega], [-omega, sigma]] per mode); then xi' = Lambda xi + W B tau is
    block diagonal, and over a period h with tau held xi_{k+1} = T xi_k + gamma tau_k exactly, T = expm(Lambda h)
    (tridiagonal storage) and gamma = int_0^h expm(Lambda s) ds W B, both from one expm (Van Loan)."""

    V: np.ndarray  # (2N, 2N) real modal basis
    W: np.ndarray  # its inverse
    Lam: np.ndarray  # (2N, 2N) real block diagonal
    WB: np.ndarray  # (2N,)
    xp: np.ndarray  # (1 + 2J, 2N): x_p(t) = xp[0] + sum_j xp[1+2j] sin w_j t + xp[2+2j] cos w_j t
    omegas: np.ndarray  # (J,)

    def periodic(self, t: float) -> np.ndarray:
        """x_p(t): the periodic response to the forcing at t."""
        q = np.array([f(w * t) for w in self.omegas for f in (math.sin, math.cos)])
        return self.xp[0] + q @ self.xp[1:]


def modal(fo: Forcing) -> Modal:
    """Diagonalise A (real block form) and solve for the periodic response; refuse a model where either is
    numerically unsafe (an ill-conditioned modal basis, a forcing at a natural frequency of an undamped model)."""
    from scipy.linalg import cdf2rdf, eig  # here: riser-hil imports this module and never needs scipy (0.19 s)

    lam, vec = eig(fo.A)
    scale = float(np.max(np.abs(lam)))
    Lam, V = cdf2rdf(lam, vec)
    W = np.linalg.inv(V)
    cond = float(np.linalg.norm(V, 1) * np.linalg.norm(W, 1))  # the 1-norm condition number (no SVD needed)
    if not cond < COND_MAX:
        raise ConfigError(f"grid.integrator=exact: the modal basis of this model is ill-conditioned (cond {cond:.2g}, "
                          f"e.g. a mode damped near critically); use grid.integrator=fd")
    n, J = fo.A.shape[0], fo.omegas.shape[0]
    xp = np.zeros((1 + 2 * J, n))
    xp[0] = -np.linalg.solve(fo.A, fo.c)  # the static response to the constant forcing (A is invertible: K > 0)
    for j, w in enumerate(fo.omegas):
        gap = float(np.min(np.abs(1j * w - lam)))
        if not gap > RESONANCE_TOL * scale:
            raise ConfigError(f"grid.integrator=exact: a forcing frequency ({w:g} rad/s) is a natural frequency of "
                              f"the undamped model (resonance: no periodic response); use grid.integrator=fd")
        # e_s sin wt + e_c cos wt = Re(F e^{iwt}), F = e_c - i e_s; its response is Re(Z e^{iwt}), Z = (iw - A)^-1 F
        Z = np.linalg.solve(1j * w * np.eye(n) - fo.A, fo.E[:, 2 * j + 1] - 1j * fo.E[:, 2 * j])
        xp[1 + 2 * j], xp[2 + 2 * j] = -Z.imag, Z.real
    return Modal(V, W, Lam, W @ fo.B, xp, fo.omegas)


def modal_transition(mo: Modal, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(T as its three diagonals (3, 2N): sub, main, super; gamma (2N,)) over h seconds, from one matrix
    exponential of the augmented modal system [[Lambda, W B], [0, 0]] (Van Loan). Its T is exactly block
    diagonal: the Pade and squaring steps of expm keep the zero blocks zero (checked)."""
    from scipy.linalg import expm

    n = mo.Lam.shape[0]
    Z = np.zeros((n + 1, n + 1))
    Z[:n, :n] = mo.Lam
    Z[:n, n] = mo.WB
    F = expm(Z * h)
    T, gam = F[:n, :n], F[:n, n].copy()
    tri = np.zeros((3, n))
    tri[0, 1:] = np.diag(T, -1)
    tri[1] = np.diag(T)
    tri[2, :-1] = np.diag(T, 1)
    off = T - np.diag(tri[0, 1:], -1) - np.diag(tri[1]) - np.diag(tri[2, :-1], 1)
    assert not np.any(off), "expm of the block-diagonal modal matrix is not tridiagonal"
    return tri, gam


class ExactArrays(NamedTuple):
    """What the exact kernels read (ExactPlant.arrays). p holds p(t_n) on the sensor nodes N-2..N always, and
    on every node after exact_profile (at trace rows, every MAX_P_EVERY samples, and when a driver asks)."""

    xi: np.ndarray  # (2N + 2,): 0, the modal deviation xi_1..xi_2N, 0 (padded for the tridiagonal product)
    p: np.ndarray  # (N + 1,) p_0..p_N [m]; p_0 = 0 (clamped)
    q: np.ndarray  # (2J,) sin w_j t, cos w_j t at the current time
    tri: np.ndarray  # (3, 2N) T over one control period: sub, main, super diagonal
    gam: np.ndarray  # (2N,) gamma over one control period
    tri_rem: np.ndarray  # the same over the partial last period (or the full period's, unused)
    gam_rem: np.ndarray
    vt: np.ndarray  # (2N, N + 1) V^T on the displacement rows (column 0: p_0, zero)
    xp: np.ndarray  # (1 + 2J, N + 1) the periodic response on the nodes
    exo: np.ndarray  # (J,) [rad/s]
    scal: np.ndarray  # X_DT, X_DX, X_D_MEAN, X_H, X_H_REM, X_N_CTRL, X_N_REM
    d_amp: np.ndarray  # d(t) sinusoids
    d_om: np.ndarray
    d_ph: np.ndarray
    y: np.ndarray  # work (2N,)


@njit(cache=True)
def exact_disturbance(ea, t):
    """d(t) = mean + sum_j a_j sin(w_j t + phi_j) [N], evaluated directly."""
    d = ea.scal[X_D_MEAN]
    for j in range(ea.d_amp.shape[0]):
        d += ea.d_amp[j] * math.sin(ea.d_om[j] * t + ea.d_ph[j])
    return d


@njit(cache=True, inline="always")
def _set_time(ea, t):
    """q <- (sin w_j t, cos w_j t): the exosystem at t, evaluated from t itself (never propagated)."""
    for j in range(ea.exo.shape[0]):
        ea.q[2 * j] = math.sin(ea.exo[j] * t)
        ea.q[2 * j + 1] = math.cos(ea.exo[j] * t)


@njit(cache=True, inline="always")
def exact_rows(ea, r0, r1):
    """p[r] = x_p(t)[r] + (V xi)[r] for the nodes r0..r1-1. Each node's sum is formed in the same order whatever
    the range, so the sensor nodes are bit-identical whether computed alone or with the whole profile."""
    p, xp, q, xi, vt = ea.p, ea.xp, ea.q, ea.xi, ea.vt
    for r in range(r0, r1):
        p[r] = xp[0, r]
    for j in range(q.shape[0]):
        qj = q[j]
        for r in range(r0, r1):
            p[r] += xp[1 + j, r] * qj
    for i in range(vt.shape[0]):
        xii = xi[i + 1]
        for r in range(r0, r1):
            p[r] += vt[i, r] * xii


@njit(cache=True, inline="always")
def _sensors(ea):
    """exact_rows for the sensor nodes N-2, N-1, N alone, unrolled (the same sums in the same order: bit-identical)."""
    p, xp, q, xi, vt = ea.p, ea.xp, ea.q, ea.xi, ea.vt
    N = p.shape[0] - 1
    a0, a1, a2 = xp[0, N - 2], xp[0, N - 1], xp[0, N]
    for j in range(q.shape[0]):
        qj = q[j]
        a0 += xp[1 + j, N - 2] * qj
        a1 += xp[1 + j, N - 1] * qj
        a2 += xp[1 + j, N] * qj
    for i in range(vt.shape[0]):
        xii = xi[i + 1]
        a0 += vt[i, N - 2] * xii
        a1 += vt[i, N - 1] * xii
        a2 += vt[i, N] * xii
    p[N - 2], p[N - 1], p[N] = a0, a1, a2


@njit(cache=True)
def exact_profile(ea):
    """Fill p on every node at the current time (p_0 stays 0)."""
    exact_rows(ea, 1, ea.p.shape[0])


@njit(cache=True)
def exact_start(ea, t):
    """Set the exosystem to time t and fill p on every node (the start of a run)."""
    _set_time(ea, t)
    exact_profile(ea)


@njit(cache=True, inline="always")
def _step(ea, tri, gam, tau):
    """xi <- T xi + gamma tau: one exact period of the held-thrust system (T tridiagonal: 2x2 modal blocks)."""
    xi, y = ea.xi, ea.y
    n = y.shape[0]
    for i in range(n):
        y[i] = tri[0, i] * xi[i] + tri[1, i] * xi[i + 1] + tri[2, i] * xi[i + 2] + gam[i] * tau
    for i in range(n):
        xi[i + 1] = y[i]


@njit(cache=True, inline="always")
def _track(track, p, t, h, tau, gamma, with_max):
    """Metrics of the interval [t, t + h) with p = p(t) and tau held (layouts.METRICS); max over s of |p| only
    `with_max` (p is then current on every node)."""
    N = p.shape[0] - 1
    if with_max:
        amax = 0.0
        for i in range(N + 1):
            a = abs(p[i])
            if a > amax:
                amax = a
        if amax > track[M_MAX_P]:
            track[M_MAX_P] = amax
    tip = abs(p[N])
    if tip > track[M_MAX_TIP]:
        track[M_MAX_TIP] = tip
    if tip > track[M_BAND]:
        track[M_LAST_OUT] = t
    if t >= track[M_RMS_T0]:
        track[M_RMS_SUM] += p[N] * p[N] * h
        track[M_RMS_TIME] += h
    track[M_TAU2] += tau * tau * h
    if abs(tau) > track[M_MAX_TAU]:
        track[M_MAX_TAU] = abs(tau)
    if abs(gamma) > track[M_MAX_GAMMA]:
        track[M_MAX_GAMMA] = abs(gamma)


@njit(cache=True)
def exact_advance(ea, tau, gamma, n0, nsteps, track):
    """Advance the plant by `nsteps` FD steps from step n0 with tau [N] held: one exact transition (nsteps =
    one control period, or the partial last period), then the sensor nodes at the new time. The metrics of
    the period go into `track`. The ROS plant node calls this once per sensor sample; the fused loop
    (runs/loops.simulate_exact) inlines the same code (exact_period)."""
    exact_period(ea, tau, gamma, n0, nsteps, track)


@njit(cache=True, inline="always")
def exact_period(ea, tau, gamma, n0, nsteps, track):
    """exact_advance's body (inlined into the fused loop: a call with this many arrays costs more than the step)."""
    dt = ea.scal[X_DT]
    n_ctrl = int(ea.scal[X_N_CTRL])
    rem = nsteps != n_ctrl  # (no array is bound to a local here: each binding costs reference counting)
    if rem and nsteps != int(ea.scal[X_N_REM]):
        raise ValueError("exact_advance: nsteps must be one control period (or the partial last period)")
    h = ea.scal[X_H_REM] if rem else ea.scal[X_H]
    with_max = (n0 // n_ctrl) % MAX_P_EVERY == 0
    N = ea.p.shape[0] - 1
    if with_max:
        exact_rows(ea, 1, N + 1)
    _track(track, ea.p, n0 * dt, h, tau, gamma, with_max)
    if rem:
        _step(ea, ea.tri_rem, ea.gam_rem, tau)
    else:
        _step(ea, ea.tri, ea.gam, tau)
    _set_time(ea, (n0 + nsteps) * dt)
    _sensors(ea)


class ExactPlant:
    """The plant of the exact integrator; like the FD Plant it satisfies protocol.PlantLike, the interface the
    headless runner and the ROS plant node use."""

    def __init__(self, riser: Riser, grid: Grid, dt: float, p0: np.ndarray, dist: VesselDisturbance,
                 load: CurrentLoad, n_ctrl: int, n_total: int = 0) -> None:
        if not (dt > 0.0 and n_ctrl >= 1):
            raise ConfigError(f"grid.integrator=exact needs grid.dt > 0 and a control period of >= 1 step, got "
                              f"dt = {dt:g}, {n_ctrl} steps")
        self.riser, self.grid, self.dt, self.dist, self.load = riser, grid, dt, dist, load
        self.n_ctrl = n_ctrl
        self.n_rem = n_total % n_ctrl if n_total > 0 else 0
        self.forcing = forcing(riser, grid, dist, load)
        self.modal = mo = modal(self.forcing)
        N = grid.N
        tri, gam = modal_transition(mo, n_ctrl * dt)
        tri_rem, gam_rem = modal_transition(mo, self.n_rem * dt) if self.n_rem else (tri, gam)
        vt = np.zeros((2 * N, N + 1))
        vt[:, 1:] = mo.V[:N].T
        xp = np.zeros((mo.xp.shape[0], N + 1))
        xp[:, 1:] = mo.xp[:, :N]
        x0 = np.concatenate((p0[1:], np.zeros(N)))  # at rest in the initial shape
        xi = np.zeros(2 * N + 2)
        xi[1:-1] = mo.W @ (x0 - mo.periodic(0.0))
        scal = np.zeros(7)
        scal[X_DT], scal[X_DX], scal[X_D_MEAN] = dt, grid.dx, dist.mean
        scal[X_H], scal[X_H_REM] = n_ctrl * dt, self.n_rem * dt
        scal[X_N_CTRL], scal[X_N_REM] = n_ctrl, self.n_rem if self.n_rem else -1
        self._arrays = ExactArrays(xi, np.zeros(N + 1), np.zeros(2 * mo.omegas.shape[0]), tri, gam, tri_rem,
                                   gam_rem, np.ascontiguousarray(vt), np.ascontiguousarray(xp), mo.omegas, scal,
                                   dist.amplitudes, dist.omegas, dist.phases, np.zeros(2 * N))
        exact_start(self._arrays, 0.0)
        self.n = 0
        self.track = new_track(band=np.inf, rms_t0=np.inf)

    @classmethod
    def from_params(cls, params: dict, n_ctrl: int, n_total: int = 0) -> ExactPlant:
        riser = Riser.from_params(params)
        grid = Grid.make(riser, int(params["grid.segments"]))
        p0 = initial_shape(params["initial.shape"], float(params["initial.amplitude"]), grid, riser.w)
        return cls(riser, grid, float(params["grid.dt"]), p0, VesselDisturbance.from_params(params),
                   CurrentLoad.from_params(params, grid, riser), n_ctrl, n_total)

    @property
    def arrays(self) -> ExactArrays:
        return self._arrays

    @property
    def t(self) -> float:
        return self.n * self.dt

    @property
    def p(self) -> np.ndarray:
        """Current profile p(s_i, t_n) [m]: the kernel's buffer, filled on every node now."""
        exact_profile(self._arrays)
        return self._arrays.p

    @property
    def state(self) -> np.ndarray:
        """x(t_n) = (p_1..p_N, v_1..v_N) [m, m/s], from the modal state."""
        return self.modal.periodic(self.t) + self.modal.V @ self._arrays.xi[1:-1]

    def boundary(self) -> tuple[float, float, float]:
        """The sensors now: p(w), p'(w), p'''(w) from the kernel's sensor nodes (always current)."""
        y0, y1, y3 = boundary_signals(self._arrays.p, self.grid.dx)
        return float(y0), float(y1), float(y3)

    def disturbance(self) -> float:
        """d(t_n) [N], as the exact kernel records it."""
        return float(exact_disturbance(self._arrays, self.t))

    def advance(self, tau: float, nsteps: int, gamma: float = 0.0) -> None:
        """Advance one control period (nsteps = its FD steps) with thrust tau [N] held: one transition."""
        exact_advance(self._arrays, float(tau), float(gamma), self.n, int(nsteps), self.track)
        self.n += int(nsteps)

    def warm_up(self) -> None:
        """Load the compiled kernels now, on scratch copies of the state."""
        ea = self._arrays
        scratch = ea._replace(xi=ea.xi.copy(), p=ea.p.copy(), q=ea.q.copy(), y=ea.y.copy())
        exact_advance(scratch, 0.0, 0.0, 0, self.n_ctrl, new_track(np.inf, np.inf))
        exact_profile(scratch)
        exact_disturbance(scratch, 0.0)
