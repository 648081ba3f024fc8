"""Loads: d(t) tabulation against the direct formula; the Morison current load."""
from __future__ import annotations

import numpy as np
import pytest

from helpers import params_with
from riser_core import kernels as k
from riser_core.fd import Grid, Riser
from riser_core.loads import CurrentLoad, VesselDisturbance
from riser_core.simulation import Scenario, run


def test_disturbance_table_matches_the_formula_across_blocks():
    d = VesselDisturbance(3e5, [8e4, 2e4, 2e4], [0.7, 0.5, 0.9])
    dt = 2e-5
    table = k.new_dist_table()
    steps = np.r_[0:10, 4090:4100, 5_000_000:5_000_010, 123456]
    got = np.array([k.dist_at(table, int(n), dt, d.mean, d.amplitudes, d.omegas, d.phases) for n in steps])
    assert np.allclose(got, d(steps * dt), rtol=0, atol=1e-7)  # N, against 3e5 N
    assert d.bound == 4.2e5


def test_morison_shape_follows_the_formula():
    riser = Riser(1.5e7, 3e8, 500.0, 1.0, 1000.0, 9.6e6, 1.5e5)
    grid = Grid.make(riser, 20)
    load = CurrentLoad.morison(grid, riser, 1025.0, 1.2, 0.5, 1.5, 1 / 7, 0.1, 0.05)
    s = grid.s
    assert np.allclose(load.shape, 0.5 * 1025.0 * 1.2 * 0.5 * (1.5 * (s / 1000.0) ** (1 / 7)) ** 2)
    assert load(0.0)[-1] == pytest.approx(load.shape[-1])
    assert load(np.pi / 2 / 0.05)[-1] == pytest.approx(load.shape[-1] * 1.1**2)


def test_current_pushes_the_riser_downstream():
    base = run(Scenario(params_with("control.controller=none", "initial.shape=flat", *_no_d()), 60.0))
    cur = run(Scenario(params_with("control.controller=none", "initial.shape=flat", "current.model=morison",
                                   "current.variation_amplitude=0", *_no_d()), 60.0))
    assert np.max(np.abs(base.field)) == 0.0
    mid = cur.field[:, 10]
    assert mid.mean() > 0.1  # a positive drag load deflects the riser in +p
    # the static tension-string deflection under the mean load is the scale: f w^2 / (8 T) at mid-span
    f_mean = cur.params["current.rho_water"] * 0.5 * cur.params["current.C_D"] * cur.params["current.D"]
    assert mid.mean() < 10 * f_mean * 1000.0**2 / (8 * 3e8) + 1.0


def _no_d():
    return ("disturbance.mean=0", "disturbance.amplitudes=[]", "disturbance.omegas=[]")
