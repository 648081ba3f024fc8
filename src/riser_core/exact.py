"""Exact sampled-data integrator: the semi-discrete FD plant advanced by its transition matrix.

Over each control period [t_k, t_k + Tc) the thrust tau_k is held, so the semi-discrete model that fd.py
discretises in time (the same N-node riser with the vessel node, MODEL_NOTES "Discretisation")

    M p'' + C p' + K p = b (tau + d(t)) + F u(t)|u(t)|          (1)-(3), unknowns p_1..p_N

is a linear time-invariant system x' = A x + B tau + c + sum_j E_j q_j(t) with x = (p, v), whose forcing is a
constant plus sinusoids: d(t) of Section IV and the Morison current load f(s,t) = shape(s) u|u| with
u = 1 + a sin(Omega t), which for |a| <= 1 is u^2 = 1 + a^2/2 + 2a sin(Omega t) - a^2/2 cos(2 Omega t).
Each sinusoid is an exosystem q_j = (sin w_j t, cos w_j t), q_j' = S_j q_j. One matrix exponential of the
augmented system (Van Loan's trick; scipy.linalg.expm, once per scenario)

    expm([[A, B, c, E], [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, S]] Tc) = [[Phi, Gamma, c0, Psi], [0, I]]

gives x_{k+1} = Phi x_k + Gamma tau_k + c0 + Psi q(t_k) with no approximation in time: Phi = expm(A Tc),
Gamma = int_0^Tc expm(A s) ds B, and q(t_k) is evaluated from t_k itself (never propagated, so a run gives
the same numbers whether it is split into chunks or driven one sample at a time).

fd.py's central-difference scheme is not exactly this ODE: it lets a thrust step act half an FD step early
(the force of step n acts over [t_n - dt/2, t_n + dt/2)) and has O((w dt)^2) dispersion; README "Exact
sampled-data integrator" measures the difference (<= 1e-6 m in p(w,t) over 300 s at dt = 2e-5).

Metrics are accumulated at the control samples (fd: at every FD step, max over s every 16 steps): the
time-maxima and the settle time are taken over the samples t_k, the RMS and int tau^2 by the rectangle rule
over Tc. The kernel mirrors kernels.simulate (same arguments, same trace rows and field), so the Result,
trace.csv and the metrics have the same format for both integrators.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit
from scipy.linalg import expm

from . import _cache  # noqa: F401  (stale-cache guard: must precede every @njit of the package)

from .actuator import actuator_update
from .errors import ConfigError
from .fd import Grid, Riser, initial_shape, lumped_damping, lumped_mass, stiffness_matrix
from .kernels import boundary_signals, record_row
from .layouts import METRICS
from .laws import controller_update
from .loads import CurrentLoad, VesselDisturbance
from .plant import new_track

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


def transition(fo: Forcing, h: float) -> np.ndarray:
    """The combined one-period map G = [Phi | Gamma | c0 | Psi] over h seconds (2N x (2N + 2 + 2J)), from one
    matrix exponential of the augmented system (Van Loan): exact for the held thrust and the sinusoids."""
    n, J = fo.A.shape[0], fo.omegas.shape[0]
    size = n + 2 + 2 * J
    Z = np.zeros((size, size))
    Z[:n, :n] = fo.A
    Z[:n, n] = fo.B
    Z[:n, n + 1] = fo.c
    Z[:n, n + 2:] = fo.E
    for j, w in enumerate(fo.omegas):  # (sin, cos)' = w (cos, -sin)
        r = n + 2 + 2 * j
        Z[r, r + 1] = w
        Z[r + 1, r] = -w
    return expm(Z * h)[:n, :]


def _kernel_matrix(G: np.ndarray, N: int) -> np.ndarray:
    """G laid out for the kernel: rows/columns on the kernel state (p_0..p_N, v_1..v_N), transposed so that the
    product is a sum of axpys over contiguous rows (vectorisable without reassociating any sum)."""
    n = 2 * N
    L = n + 1 + G.shape[1] - n  # p_0, the 2N state columns, then tau, 1 and the exosystem
    K = np.zeros((n + 1, L))
    K[1:, 1:] = G  # row and column 0 (p_0 = 0, clamped) stay zero
    return np.ascontiguousarray(K.T)


class ExactArrays(NamedTuple):
    """What the exact kernels read (ExactPlant.arrays)."""

    x: np.ndarray  # (p_0..p_N, v_1..v_N): p_0 = 0 always
    gt: np.ndarray  # the one-period map, transposed: (2N + 3 + 2J) x (2N + 1)
    gt_rem: np.ndarray  # the same over the partial last period (n_rem FD steps), or a 1 x 1 dummy
    exo: np.ndarray  # (J,) exosystem frequencies [rad/s]
    scal: np.ndarray  # X_DT, X_DX, X_D_MEAN, X_H, X_H_REM, X_N_CTRL, X_N_REM
    d_amp: np.ndarray  # d(t) sinusoids
    d_om: np.ndarray
    d_ph: np.ndarray
    z: np.ndarray  # work: (x, tau, 1, q)
    y: np.ndarray  # work: the new x


@njit(cache=True)
def exact_disturbance(ea, t):
    """d(t) = mean + sum_j a_j sin(w_j t + phi_j) [N], evaluated directly."""
    d = ea.scal[X_D_MEAN]
    for j in range(ea.d_amp.shape[0]):
        d += ea.d_amp[j] * math.sin(ea.d_om[j] * t + ea.d_ph[j])
    return d


@njit(cache=True, inline="always")
def _transition(ea, gt, t, tau):
    """x <- G (x, tau, 1, q(t)): one exact step of the held-thrust system from t (in place)."""
    x, z, y = ea.x, ea.z, ea.y
    n1 = x.shape[0]
    for i in range(n1):
        z[i] = x[i]
    z[n1] = tau
    z[n1 + 1] = 1.0
    for j in range(ea.exo.shape[0]):
        z[n1 + 2 + 2 * j] = math.sin(ea.exo[j] * t)
        z[n1 + 3 + 2 * j] = math.cos(ea.exo[j] * t)
    for i in range(n1):
        y[i] = 0.0
    for c in range(z.shape[0]):
        zc = z[c]
        for i in range(n1):
            y[i] += gt[c, i] * zc
    for i in range(n1):
        x[i] = y[i]


@njit(cache=True, inline="always")
def _track(track, p, t, h, tau, gamma):
    """Metrics of the interval [t, t + h) with p = p(t) and tau held (layouts.METRICS)."""
    N = p.shape[0] - 1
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
    """Advance the plant by `nsteps` FD steps from step n0 with tau held: one exact transition (nsteps = one
    control period, or the partial last period). The ROS plant node calls this once per sensor sample."""
    dt = ea.scal[X_DT]
    N = (ea.x.shape[0] - 1) // 2
    if nsteps == int(ea.scal[X_N_CTRL]):
        gt, h = ea.gt, ea.scal[X_H]
    elif nsteps == int(ea.scal[X_N_REM]):
        gt, h = ea.gt_rem, ea.scal[X_H_REM]
    else:
        raise ValueError("exact_advance: nsteps must be one control period (or the partial last period)")
    t = n0 * dt
    _track(track, ea.x[:N + 1], t, h, tau, gamma)
    _transition(ea, gt, t, tau)


@njit(cache=True)
def simulate(ea, ctrl, act, hold, n_ctrl, n_out, n0, n1, trace, field, track):
    """kernels.simulate for the exact plant: control every n_ctrl steps, a trace row every n_out steps (a
    multiple of n_ctrl), one transition per control period. Same arguments, rows and field."""
    dt = ea.scal[X_DT]
    dx = ea.scal[X_DX]
    Tc = n_ctrl * dt
    N = (ea.x.shape[0] - 1) // 2
    p = ea.x[:N + 1]
    n = n0
    while n < n1:
        y0, y1, y3 = boundary_signals(p, dx)
        gamma = controller_update(ctrl.kind, ctrl.gains, ctrl.state, y0, y1, y3, Tc)
        hold[0] = actuator_update(act.params, act.state, gamma, Tc)
        hold[1] = gamma
        if n % n_out == 0:
            record_row(trace[n // n_out], n * dt, p, dx, hold[0], exact_disturbance(ea, n * dt), ctrl.state)
            field[n // n_out, :] = p
        nsteps = min(n_ctrl, n1 - n)
        exact_advance(ea, hold[0], hold[1], n, nsteps, track)
        n += nsteps


class ExactPlant:
    """The plant of the exact integrator, with the interface of plant.Plant that the drivers use (p, n, t, dt,
    grid, riser, track, boundary, advance, disturbance, warm_up)."""

    def __init__(self, riser: Riser, grid: Grid, dt: float, p0: np.ndarray, dist: VesselDisturbance,
                 load: CurrentLoad, n_ctrl: int, n_total: int = 0) -> None:
        if not (dt > 0.0 and n_ctrl >= 1):
            raise ConfigError(f"grid.integrator=exact needs grid.dt > 0 and a control period of >= 1 step, got "
                              f"dt = {dt:g}, {n_ctrl} steps")
        self.riser, self.grid, self.dt, self.dist, self.load = riser, grid, dt, dist, load
        self.n_ctrl = n_ctrl
        self.n_rem = n_total % n_ctrl if n_total > 0 else 0
        self.forcing = forcing(riser, grid, dist, load)
        N = grid.N
        gt = _kernel_matrix(transition(self.forcing, n_ctrl * dt), N)
        gt_rem = _kernel_matrix(transition(self.forcing, self.n_rem * dt), N) if self.n_rem else np.zeros((1, 1))
        x = np.zeros(2 * N + 1)
        x[:N + 1] = p0
        x[0] = 0.0
        scal = np.zeros(7)
        scal[X_DT], scal[X_DX], scal[X_D_MEAN] = dt, grid.dx, dist.mean
        scal[X_H], scal[X_H_REM] = n_ctrl * dt, self.n_rem * dt
        scal[X_N_CTRL], scal[X_N_REM] = n_ctrl, self.n_rem if self.n_rem else -1
        self._arrays = ExactArrays(x, gt, gt_rem, self.forcing.omegas, scal, dist.amplitudes, dist.omegas,
                                   dist.phases, np.zeros(gt.shape[0]), np.zeros(2 * N + 1))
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
        """Current profile p(s_i, t_n) [m] (a view)."""
        return self._arrays.x[:self.grid.N + 1]

    @property
    def v(self) -> np.ndarray:
        """Current velocities of nodes 1..N [m/s] (a view)."""
        return self._arrays.x[self.grid.N + 1:]

    def boundary(self) -> tuple[float, float, float]:
        y0, y1, y3 = boundary_signals(self.p, self.grid.dx)
        return float(y0), float(y1), float(y3)

    def disturbance(self) -> float:
        """d(t_n) [N], as the exact kernel records it."""
        return float(exact_disturbance(self._arrays, self.n * self.dt))

    def advance(self, tau: float, nsteps: int, gamma: float = 0.0) -> None:
        """Advance one control period (nsteps = its FD steps) with thrust tau [N] held: one transition."""
        exact_advance(self._arrays, float(tau), float(gamma), self.n, int(nsteps), self.track)
        self.n += int(nsteps)

    def warm_up(self) -> None:
        """Load the compiled kernels now, on scratch copies of the state."""
        ea = self._arrays
        scratch = ea._replace(x=ea.x.copy(), z=ea.z.copy(), y=ea.y.copy())
        exact_advance(scratch, 0.0, 0.0, 0, self.n_ctrl, new_track(np.inf, np.inf))
        exact_disturbance(scratch, 0.0)
        self.boundary()
