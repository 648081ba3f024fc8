"""riser_core.control.guards: which samples reach the adaptive laws, the safe command, staleness, the gap bridge.

Hand-made sample streams through a real Controller; time is injected (no clock is read)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from helpers import params_with
from riser_core.control.controllers import Controller
from riser_core.errors import ConfigError
from riser_core.control.guards import GuardConfig, InputGuard, Verdict, bridge_gap
from riser_core.tables.layouts import STATE

TC = 0.01
PERIOD_NS = 10_000_000


def signals(k: int) -> tuple[float, float, float]:
    """A smooth, non-trivial boundary signal at sample k (p(w) [m], p'(w), p'''(w))."""
    t = k * TC
    return 2.0 + 0.3 * math.sin(0.9 * t), 1e-3 * math.cos(0.4 * t) + 2e-3, -1e-7 * (1.0 + 0.5 * math.sin(0.3 * t))


def guarded_run(controller: Controller, guard: InputGuard, stream, now: float = 0.0) -> list[tuple[int, str, float]]:
    """Feed (stamp ns, y0, y1, y3) samples as controller_node does; returns (stamp, reason, command) per sample."""
    out = []
    for ns, y0, y1, y3 in stream:
        v = guard.check(ns, y0, y1, y3, now)
        if v.accept:
            bridge_gap(controller.kind, controller.gains, controller.state, y0, y1, y3, v.gap)
            gamma = controller.update(y0, y1, y3)
            guard.commanded(ns, gamma)
        else:
            gamma = guard.answer(ns, v)
        out.append((ns, v.reason, gamma))
    return out


def make(name: str = "adaptive_inverse_sd", safe: str = "hold", rate: float = 1e6):
    params = params_with(f"control.controller={name}", "control.period=0.01")
    return Controller(name, params, TC), InputGuard(GuardConfig(PERIOD_NS, 0.2, safe, rate))


@pytest.mark.parametrize("name", ["adaptive_inverse_sd", "adaptive_inverse_hil", "he2011"])
def test_duplicates_and_out_of_order_stamps_never_reach_the_law(name):
    """The same good samples with re-sent and reordered stamps among them leave the law's state bit for bit
    where the clean stream leaves it, and each such sample is answered with the command in force."""
    clean_ctrl, clean_guard = make(name)
    clean = [(k * PERIOD_NS, *signals(k)) for k in range(60)]
    ref = guarded_run(clean_ctrl, clean_guard, clean)
    ctrl, guard = make(name)
    noisy = []
    for k, sample in enumerate(clean):
        noisy.append(sample)
        if k % 7 == 3:
            noisy.append((sample[0], 99.0, 1.0, 1.0))  # a re-send with other values: still a duplicate
        if k % 11 == 5:
            noisy.append(clean[k - 3])  # an old stamp arriving late
    got = guarded_run(ctrl, guard, noisy)
    assert np.array_equal(ctrl.state, clean_ctrl.state)
    assert [g for g in got if g[1] == "ok"] == ref
    last = {}
    for _ns, reason, gamma in got:
        if reason == "ok":
            last["cmd"] = gamma
        else:
            assert reason in ("duplicate", "out_of_order") and gamma == last["cmd"]
    assert guard.counts["duplicate"] == 9 and guard.counts["out_of_order"] == 5
    assert guard.episodes == 5  # each late stamp is an episode (logged once), a re-send is not
    assert guard.episode is None and guard.stats()["guard.state"] == "ok"


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_nonfinite_values_are_held_out_and_the_estimates_resume_from_where_they_were(bad):
    ctrl, guard = make("adaptive_inverse_sd")
    stream = [(k * PERIOD_NS, *signals(k)) for k in range(40)]
    guarded_run(ctrl, guard, stream[:20])
    before = ctrl.state.copy()
    good_command = guard.last_good_command
    bad_stream = [(stream[k][0], *(bad if i == k % 3 else v for i, v in enumerate(stream[k][1:]))) for k in range(20, 25)]
    got = guarded_run(ctrl, guard, bad_stream)
    assert [r for _, r, _ in got] == ["nonfinite"] * 5
    assert [g for _, _, g in got] == [good_command] * 5  # hold: the last command computed from good input
    assert np.array_equal(ctrl.state, before)  # the law never ran: no NaN anywhere, nothing integrated
    assert guard.episodes == 1 and guard.episode is not None and guard.episode.rejected == 5
    resumed = guarded_run(ctrl, guard, stream[25:26])
    # exactly where a controller that never saw the bad samples is after the same gap (bridged) and sample 25
    ref, _ = make("adaptive_inverse_sd")
    guarded_run(ref, InputGuard(guard.cfg), stream[:20])
    bridge_gap(ref.kind, ref.gains, ref.state, *stream[25][1:], 6)
    ref.update(*stream[25][1:])
    assert np.array_equal(ctrl.state, ref.state) and ctrl.state[STATE["D_hat"]] != before[STATE["D_hat"]]
    resumed += guarded_run(ctrl, guard, stream[26:])
    assert all(r == "ok" for _, r, _ in resumed) and all(math.isfinite(g) for _, _, g in resumed)
    assert np.all(np.isfinite(ctrl.state)) and guard.episode is None
    assert guard.stats() == {"guard.nonfinite": 5, "guard.duplicate": 0, "guard.out_of_order": 0, "guard.stale": 0,
                             "guard.accepted": 35, "guard.safe_answers": 5, "guard.episodes": 1, "guard.stalls": 0,
                             "guard.state": "ok"}


def test_the_first_difference_after_a_gap_is_the_mean_rate_over_the_gap():
    """After samples 20-22 are rejected, sample 23's backward difference is (y_23 - y_19) / (4 Tc): the rate over
    the interval actually observed, not (y_23 - y_19) / Tc, which would be four times too large."""
    ctrl, guard = make("adaptive_inverse_sd")
    stream = [(k * PERIOD_NS, *signals(k)) for k in range(30)]
    guarded_run(ctrl, guard, stream[:20])
    guarded_run(ctrl, guard, [(stream[k][0], math.nan, *stream[k][2:]) for k in range(20, 23)])
    v = guard.check(*stream[23], 0.0)
    assert v.accept and v.gap == 4
    bridge_gap(ctrl.kind, ctrl.gains, ctrl.state, *stream[23][1:], v.gap)
    ctrl.update(*stream[23][1:])
    for i, slot in ((1, "v0"), (2, "v1"), (3, "v3")):
        expected = (stream[23][i] - stream[19][i]) / (4 * TC)
        assert ctrl.state[STATE[slot]] == pytest.approx(expected, rel=1e-9, abs=0.0)
        assert expected != 0.0
    # without the bridge the same law sees the gap as one period
    raw, raw_guard = make("adaptive_inverse_sd")
    guarded_run(raw, raw_guard, stream[:20])
    raw.update(*stream[23][1:])
    assert raw.state[STATE["v0"]] == pytest.approx((stream[23][1] - stream[19][1]) / TC, rel=1e-9)


def test_hil_law_restarts_its_second_difference_after_a_gap():
    """adaptive_inverse_hil's thrust-error regressor (a second difference of p(w)) across a gap would be noise:
    it is zero for the two samples after the gap (as at the start) and then runs again."""
    ctrl, guard = make("adaptive_inverse_hil")
    stream = [(k * PERIOD_NS, *signals(k)) for k in range(40)]
    guarded_run(ctrl, guard, stream[:20])
    assert ctrl.state[STATE["thrust_error"]] != 0.0
    guarded_run(ctrl, guard, [(stream[k][0], stream[k][1], math.inf, stream[k][3]) for k in range(20, 26)])
    errors = []
    for sample in stream[26:30]:
        guarded_run(ctrl, guard, [sample])
        errors.append(ctrl.state[STATE["thrust_error"]])
    assert errors[0] == errors[1] == 0.0 and errors[2] != 0.0 and errors[3] != 0.0


def test_ramp_takes_the_command_to_zero_at_the_stated_rate_of_sample_time():
    ctrl, guard = make("adaptive_inverse_sd", safe="ramp", rate=5e6)
    stream = [(k * PERIOD_NS, *signals(k)) for k in range(300)]
    guarded_run(ctrl, guard, stream[:10])
    g0 = guard.last_good_command
    assert abs(g0) > 5e4  # non-trivial: the ramp takes a few samples
    bad = [(s[0], math.nan, *s[2:]) for s in stream[10:300]]
    got = guarded_run(ctrl, guard, bad)
    for ns, _, gamma in got:
        elapsed = (ns - 10 * PERIOD_NS) / 1e9
        assert gamma == pytest.approx(math.copysign(max(0.0, abs(g0) - 5e6 * elapsed), g0), rel=1e-12, abs=1e-6)
    assert got[0][2] == g0 and got[-1][2] == 0.0


def test_stale_starts_after_the_timeout_of_the_last_complete_sample_and_answers_without_the_dead_sensor():
    guard = InputGuard(GuardConfig(PERIOD_NS, 0.2, "hold", 1e5))
    assert not guard.check_stale(10.0, 0)  # never before the first complete sample: still starting up
    for i in range(3):
        guard.sensor_seen(i, 0, 1.0)
    assert guard.check(0, 1.0, 2.0, 3.0, 1.0).accept
    guard.commanded(0, 5.0e5)
    guard.sensor_seen(0, PERIOD_NS, 1.01)  # sample 1: displacement and slope come, the shear gauge has died
    guard.sensor_seen(1, PERIOD_NS, 1.01)
    for t in (1.05, 1.15, 1.2):
        assert not guard.check_stale(t, PERIOD_NS)
    assert not guard.answerable([1.0, 2.0, None]) and not guard.overdue([1.0, 2.0, None], 1.25)
    assert guard.check_stale(1.25, PERIOD_NS)
    assert not guard.check_stale(1.3, PERIOD_NS)  # counted once per silence
    assert guard.counts["stale"] == 1 and guard.episode is not None and guard.episode.reason == "stale"
    # the first sample of the silence: shear silent for > 0.2 s of wall time; on arrival it could be in flight
    assert guard.overdue([1.0, 2.0, None], 1.25) and not guard.answerable([1.0, 2.0, None])
    assert guard.overdue([1.0, 2.0, None], 1.205)  # shear silent for 0.205 s ...
    assert not guard.overdue([1.0, None, None], 1.205)  # ... the slope spoke 0.195 s ago: not silent yet
    assert guard.answer(PERIOD_NS, Verdict(False, "stale", 0)) == 5.0e5  # hold
    # from then on on arrival: the shear also missed sample 1; the slope did not, so it is waited for
    assert guard.answerable([1.0, 2.0, None]) and not guard.answerable([1.0, None, None])
    assert guard.check(5 * PERIOD_NS, 1.0, 2.0, 3.0, 1.3).gap == 5
    ended = guard.commanded(5 * PERIOD_NS, 1.0)
    assert ended is not None and ended.reason == "stale" and ended.rejected == 1
    assert guard.episode is None and not guard.is_stale(1.3) and not guard.answerable([1.0, 2.0, None])


def test_a_stall_of_the_controller_itself_is_not_a_silence_of_its_sensors():
    """A controller process that did not run for 1.5 s (stopped, or starved by a loaded machine) reads the
    messages queued meanwhile before it calls a sensor silent: a sample half in when it stalled completes and
    reaches the law; a sensor silent while the controller runs is still called stale after stale_timeout."""
    guard = InputGuard(GuardConfig(PERIOD_NS, 1.0, "hold", 1e5))
    assert guard.cfg.check_period == 0.25
    for i in range(3):
        guard.sensor_seen(i, 0, 1.0)
    assert guard.check(0, 1.0, 2.0, 3.0, 1.0).accept
    guard.commanded(0, 5.0e5)
    guard.sensor_seen(0, PERIOD_NS, 1.01)  # sample 1: the displacement is in, then the controller stalls
    assert not guard.check_stale(2.51, PERIOD_NS)  # 1.5 s later its check timer fires first ...
    assert not guard.overdue([1.0, None, None], 2.51) and not guard.answerable([1.0, None, None])
    assert guard.stalls == 1 and guard.stats()["guard.stalls"] == 1 and guard.asleep == pytest.approx(1.25)
    guard.sensor_seen(1, PERIOD_NS, 2.51)  # ... then the slope and the shear queued during the stall are read
    guard.sensor_seen(2, PERIOD_NS, 2.51)
    assert guard.check(PERIOD_NS, 1.0, 2.0, 3.0, 2.51) == Verdict(True, "ok", 1)
    guard.commanded(PERIOD_NS, 4.0e5)
    guard.sensor_seen(0, 2 * PERIOD_NS, 2.52)  # sample 2: the slope and the shear die; the controller runs on
    t, stale_at = 2.52, None
    while stale_at is None and t < 5.0:
        t += 0.25
        if guard.check_stale(t, 2 * PERIOD_NS):
            stale_at = t
    assert stale_at == pytest.approx(3.52) and guard.stalls == 1  # first check more than 1.0 s after 2.51
    assert guard.overdue([1.0, None, None], stale_at)


def test_guard_parameters_are_checked_and_lockstep_waits_for_a_resend():
    params = params_with()
    assert GuardConfig.from_params(params, PERIOD_NS).stale_timeout == 4 * params["hil.resend_timeout"] == 2.0
    rt = params_with("hil.mode=realtime")
    assert GuardConfig.from_params(rt, PERIOD_NS).stale_timeout == rt["guard.stale_timeout"] == 0.2
    for sets, msg in ((["guard.safe_command=zero"], "guard.safe_command: 'zero' is not allowed; allowed: one of hold, ramp"),
                      (["guard.safe_command=ramp", "guard.ramp_rate=0"], r"guard.ramp_rate must be > 0, got 0.0; allowed: a number > 0 \[N/s\]"),
                      (["guard.stale_timeout=0"], r"guard.stale_timeout must be > 0, got 0.0; allowed: a number > 0 \[s\]")):
        with pytest.raises(ConfigError, match=msg):
            GuardConfig.from_params(params_with(*sets, "hil.mode=realtime"), PERIOD_NS)
