"""riser_core.checkpoint: a controller's learned state survives a restart exactly, and only into the same law."""
from __future__ import annotations

import json

import numpy as np
import pytest

from riser_core import checkpoint as ck
from riser_core.controllers import Controller
from riser_core.errors import ConfigError
from riser_core.layouts import STATE
from riser_core.params import default_params, merge

ESTIMATES = ("lambda_hat", "T_hat", "EI_hat", "m_hat", "d_a_hat", "D_hat")


def learned(name: str = "adaptive_inverse_hil", period: float = 0.01, updates: dict | None = None,
            samples: int = 300) -> Controller:
    """A controller that has run `samples` samples of a decaying oscillation (its estimates moved)."""
    params = merge(default_params(), updates or {}, "test")
    ctrl = Controller(name, params, period)
    for k in range(samples):
        t = k * period
        ctrl.update(2.0 * np.cos(0.8 * t) * np.exp(-0.05 * t), 2e-3 * np.sin(0.8 * t), 1e-6 * np.cos(0.8 * t))
    return ctrl


def test_resumed_state_equals_the_checkpointed_one(tmp_path):
    ctrl = learned()
    path = tmp_path / "c.json"
    ck.write(path, ctrl, 2_990_000_000)
    fresh = Controller("adaptive_inverse_hil", default_params(), 0.01)
    moved = [n for n in ESTIMATES if n in STATE.names and fresh.state[STATE[n]] != ctrl.state[STATE[n]]]
    assert len(moved) >= 2, "the test controller must have learned something"
    got = ck.restore(path, fresh, restart_history=False)
    assert got.stamp_ns == 2_990_000_000 and got.law == ctrl.spec.law
    np.testing.assert_array_equal(fresh.state, ctrl.state)  # bit for bit, every field
    # the same next sample gives the same command: nothing learned was lost
    assert fresh.update(0.3, 1e-4, 2e-7) == ctrl.update(0.3, 1e-4, 2e-7)


def test_restart_history_keeps_every_estimate_and_restarts_the_differences(tmp_path):
    ctrl = learned("adaptive_inverse")
    path = tmp_path / "c.json"
    ck.write(path, ctrl, 10)
    fresh = Controller("adaptive_inverse", default_params(), 0.01)
    ck.restore(path, fresh)
    for i, name in enumerate(STATE.names):
        want = 0.0 if name in ("init", "samples") else ctrl.state[i]
        assert fresh.state[i] == want, name
    # after a gap, the first sample has zero differences (as a first sample), not (y - y_before_the_gap) / Tc
    fresh.update(5.0, 0.0, 0.0)
    assert fresh.state[STATE["v0"]] == 0.0


def test_the_file_is_replaced_atomically_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "c.json"
    ctrl = learned(samples=10)
    ck.write(path, ctrl, 1)
    first_inode = path.stat().st_ino
    ck.write(path, learned(samples=20), 2)
    assert path.stat().st_ino != first_inode  # a new file renamed over the old one, not rewritten in place
    assert [p.name for p in tmp_path.iterdir()] == ["c.json"]
    assert json.loads(path.read_text())["stamp_ns"] == 2


@pytest.mark.parametrize("other, updates, period, match", [
    ("adaptive_inverse", {}, 0.01, "written by controller 'adaptive_inverse_hil'"),
    ("adaptive_inverse_hil", {}, 0.001, "sample period"),
    ("adaptive_inverse_hil", {"adaptive_inverse_hil.kappa1": 1.0e+6}, 0.01, "other gains"),
])
def test_a_checkpoint_of_another_law_period_or_gains_is_refused(tmp_path, other, updates, period, match):
    path = tmp_path / "c.json"
    ck.write(path, learned(), 5)
    target = Controller(other, merge(default_params(), updates, "test"), period)
    before = target.state.copy()
    with pytest.raises(ConfigError, match=match):
        ck.restore(path, target)
    np.testing.assert_array_equal(target.state, before)  # untouched


@pytest.mark.parametrize("text, match", [
    ("", "invalid JSON"), ("{}", "format must be"), ('{"format": "riser-controller-checkpoint/1"}', "missing"),
])
def test_a_broken_file_is_one_clear_error(tmp_path, text, match):
    path = tmp_path / "c.json"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match):
        ck.restore(path, Controller("adaptive_inverse", default_params(), 0.01))
    with pytest.raises(ConfigError, match="cannot read"):
        ck.read(tmp_path / "missing.json")
