"""Finite-difference discretisation of the riser PDE (1)-(3): grid, operators, stability, energy.

Grid: s_i = i dx, i = 0..N, dx = w / N. Node 0 is clamped (p_0 = 0); nodes 1..N are unknowns.
Ghost points (docs/model_notes.md, "Discretisation"):
    p'(0) = 0  ->  p_-1 = p_1
    p''(w) = 0 ->  p_N+1 = 2 p_N - p_N-1      (so the second difference q_N is zero)
Interior nodes i = 1..N-1 carry (1):
    rho p_i'' = -EI D4 p_i + T D2 p_i - c p_i' + f_i
The top node N carries the vessel equation (3) with half a segment of riser lumped into it:
    (m + rho dx/2) p_N'' + T p'_w - EI p'''_w + (d_a + c dx/2) p_N' = tau + d + f_N dx/2
with the boundary signals the sensors report (one-sided, taken at the top half-cell):
    p'_w   = (p_N - p_N-1) / dx
    p'''_w = (q_N - q_N-1) / dx = -(p_N-2 - 2 p_N-1 + p_N) / dx^3
This is exactly the Euler-Lagrange system of the discrete energy
    E = 1/2 v^T M v + EI dx/2 [q_0^2/2 + sum_{k=1}^{N-1} q_k^2] + T dx/2 sum_k ((p_k+1 - p_k)/dx)^2,
so the stiffness K is symmetric positive definite, the undamped scheme conserves energy, and the
explicit central-difference scheme is stable for dt < 2 / omega_max, omega_max^2 = max eig(M^-1 K).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, StabilityError


@dataclass(frozen=True)
class Riser:
    """Physical parameters of (1)-(3), SI units."""

    EI: float  # bending stiffness [N m^2]
    T: float  # tension [N]
    rho: float  # mass per unit length [kg/m]
    c: float  # distributed damping [N s/m^2]
    w: float  # length [m]
    m: float  # vessel mass [kg]
    d_a: float  # vessel damping [N s/m]

    @classmethod
    def from_params(cls, params: dict) -> Riser:
        values = {k: float(params[f"riser.{k}"]) for k in ("EI", "T", "rho", "c", "w", "m", "d_a")}
        for k in ("EI", "T", "rho", "w", "m"):
            if values[k] <= 0.0:
                raise ConfigError(f"riser.{k} must be > 0, got {values[k]}")
        for k in ("c", "d_a"):
            if values[k] < 0.0:
                raise ConfigError(f"riser.{k} must be >= 0, got {values[k]}")
        return cls(**values)


@dataclass(frozen=True)
class Grid:
    """Spatial grid: N segments of length dx; node i at s_i = i dx."""

    N: int
    dx: float

    @classmethod
    def make(cls, riser: Riser, N: int) -> Grid:
        if N < 4:
            raise ConfigError(f"grid.segments must be >= 4 (the bending stencil spans 5 nodes), got {N}")
        return cls(N=N, dx=riser.w / N)

    @property
    def s(self) -> np.ndarray:
        """Node positions s_0..s_N [m]."""
        return np.arange(self.N + 1) * self.dx


def lumped_mass(riser: Riser, grid: Grid) -> np.ndarray:
    """Diagonal of M for the unknowns 1..N [kg]: rho dx inside, m + rho dx/2 at the vessel node."""
    M = np.full(grid.N, riser.rho * grid.dx)
    M[-1] = riser.m + 0.5 * riser.rho * grid.dx
    return M


def lumped_damping(riser: Riser, grid: Grid) -> np.ndarray:
    """Diagonal of the damping matrix C for the unknowns 1..N [N s/m]."""
    C = np.full(grid.N, riser.c * grid.dx)
    C[-1] = riser.d_a + 0.5 * riser.c * grid.dx
    return C


def _curvature_operator(grid: Grid) -> tuple[np.ndarray, np.ndarray]:
    """Matrix D: unknowns p_1..p_N -> second differences q_0..q_N-1 (ghosts applied), and trapezoid weights."""
    N, dx = grid.N, grid.dx
    D = np.zeros((N, N))
    D[0, 0] = 2.0 / dx**2  # q_0 = (p_-1 - 2 p_0 + p_1)/dx^2 with p_-1 = p_1, p_0 = 0
    for k in range(1, N):  # q_k = (p_k-1 - 2 p_k + p_k+1)/dx^2, unknown j stands at column j-1
        if k - 1 >= 1:
            D[k, k - 2] = 1.0 / dx**2
        D[k, k - 1] = -2.0 / dx**2
        D[k, k] = 1.0 / dx**2
    weights = np.ones(N)
    weights[0] = 0.5  # q_N = 0 by the ghost point, so it contributes nothing
    return D, weights


def stiffness_matrix(riser: Riser, grid: Grid) -> np.ndarray:
    """Symmetric stiffness K (N x N) of the discrete energy: bending EI dx D^T W D plus tension T/dx G^T G."""
    N, dx = grid.N, grid.dx
    D, weights = _curvature_operator(grid)
    G = np.zeros((N, N))  # (p_k+1 - p_k) for k = 0..N-1, p_0 = 0
    for k in range(N):
        G[k, k] = 1.0
        if k >= 1:
            G[k, k - 1] = -1.0
    return riser.EI * dx * D.T @ (weights[:, None] * D) + (riser.T / dx) * G.T @ G


def _stiffness_bands(riser: Riser, grid: Grid) -> np.ndarray:
    """Lower-band storage (3 x N) of M^-1/2 K M^-1/2, built without the dense matrix (for large N)."""
    N, dx, EI, T = grid.N, grid.dx, riser.EI, riser.T
    b, t = EI / dx**3, T / dx
    diag = np.full(N, 6.0 * b + 2.0 * t)
    off1 = np.full(N - 1, -4.0 * b - t)
    off2 = np.full(N - 2, b)
    diag[0] = 7.0 * b + 2.0 * t  # row 1: ghost p_-1 = p_1 folds into the diagonal
    diag[N - 2] = 5.0 * b + 2.0 * t  # row N-1: ghost p_N+1 = 2 p_N - p_N-1
    off1[N - 2] = -2.0 * b - t  # K[N-1, N]
    diag[N - 1] = b + t  # vessel row: -EI q_N-1/dx - T (p_N - p_N-1)/dx
    Minv_sqrt = 1.0 / np.sqrt(lumped_mass(riser, grid))
    bands = np.zeros((3, N))
    bands[0] = diag * Minv_sqrt**2
    bands[1, : N - 1] = off1 * Minv_sqrt[:-1] * Minv_sqrt[1:]
    bands[2, : N - 2] = off2 * Minv_sqrt[:-2] * Minv_sqrt[2:]
    return bands


def natural_frequencies(riser: Riser, grid: Grid, count: int = 5) -> np.ndarray:
    """Lowest `count` undamped angular frequencies omega_k [rad/s] of the discrete model."""
    from scipy.linalg import eigvals_banded  # here: the controller imports this module, not scipy (0.15 s a process)

    lam = eigvals_banded(_stiffness_bands(riser, grid), lower=True, select="i", select_range=(0, count - 1))
    return np.sqrt(np.sort(lam))


def omega_max(riser: Riser, grid: Grid) -> float:
    """Largest angular frequency of the discrete model [rad/s]: numpy's symmetric eigensolver on the dense
    M^-1/2 K M^-1/2. Every scenario checks its stability when it is built, riser-hil's too, which loads no
    kernel and so needs no scipy (scipy.linalg costs a process 0.3 s of CPU; riser_core._cache keeps numba's
    BLAS check from importing it in a process that loads a kernel)."""
    bands = _stiffness_bands(riser, grid)
    N = grid.N
    dense = np.diag(bands[0])
    for k in (1, 2):
        off = np.diag(bands[k, : N - k], -k)
        dense += off + off.T
    return float(np.sqrt(np.linalg.eigvalsh(dense)[-1]))


def stable_dt_limit(riser: Riser, grid: Grid) -> float:
    """The explicit central-difference limit 2 / omega_max [s]."""
    return 2.0 / omega_max(riser, grid)


def check_stability(riser: Riser, grid: Grid, dt: float) -> float:
    """Raise StabilityError unless 0 < dt < 2/omega_max; return the limit."""
    if not dt > 0.0:
        raise ConfigError(f"grid.dt must be > 0, got {dt}")
    limit = stable_dt_limit(riser, grid)
    if dt >= limit:
        raise StabilityError(
            f"dt = {dt:g} s is unstable for N = {grid.N} segments: the explicit scheme needs "
            f"dt < 2/omega_max = {limit:.4g} s (omega_max = {2.0 / limit:.4g} rad/s); "
            f"reduce grid.dt or grid.segments"
        )
    return limit


def initial_shape(name: str, amplitude: float, grid: Grid, w: float) -> np.ndarray:
    """Initial profile p(s,0) on nodes 0..N; node 0 is forced to 0 (clamped)."""
    s = grid.s
    shapes = {
        "paper_sine": lambda: amplitude * np.sin(s / w),  # as printed; violates p'(0) = 0, p''(w) = 0 slightly
        "compatible": lambda: amplitude * (1.0 - np.cos(np.pi * s / (2.0 * w))),  # satisfies (2)
        "flat": lambda: np.zeros_like(s),
    }
    if name not in shapes:
        raise ConfigError(f"initial.shape: unknown shape '{name}'; allowed: {', '.join(shapes)}")
    p = shapes[name]()
    p[0] = 0.0
    return p
