"""Guarded controller inputs: which sensor samples may reach the adaptive laws, and what is commanded instead.

A HIL controller gets its three boundary signals p(w), p'(w), p'''(w) as separate messages, assembled by
stamp into one sample. Hardware misbehaves: a sensor returns NaN or inf, a driver re-sends or reorders
stamps, a sensor goes silent. None of that may reach the adaptive laws (14)-(23): one NaN in x (16) makes
every estimate NaN for good, and a repeated or reversed stamp would integrate them twice or backwards.
`InputGuard` decides, per complete sample, accept or reject with a reason, counts the events and tracks
episodes (a run of bad input between two good samples), and gives the safe command to send meanwhile:

  nonfinite     a value is NaN or +-inf                        -> rejected, answered with the safe command
  duplicate     the stamp was answered already (a re-send)     -> answered again with that command
  out_of_order  the stamp is older than the newest answered    -> answered with the command in force
  stale         no complete sample for `guard.stale_timeout`   -> each incomplete sample whose live sensors
                of wall time (a sensor silent)                    are in is answered with the safe command

The safe command (`guard.safe_command`): `hold` keeps the last command computed from good input; `ramp`
takes it linearly to zero at `guard.ramp_rate` [N/s] of *sample* time (the stamps), so a lockstep run with a
fault stays deterministic. Stale is wall time because it is about the wiring, not the model: in realtime
the plant keeps sampling and a silent sensor leaves samples incomplete; in lockstep simulation time
stands still while a sample waits, so a sample that cannot complete would stall the loop forever: after
the timeout it is answered with the safe command and the loop goes on without the dead sensor's data. In
lockstep the timeout is at least four hil.resend_timeout (the plant has re-sent the sample three times and
the sensor still said nothing), so that a scheduling stall of a loaded machine between two sensor messages
of one sample, or a topic standing still until the middleware repairs a sample it lost, is not taken for a
dead sensor (that would change a lockstep run). Staleness starts counting at the
first complete sample: before it the graph is still being discovered. Silence is measured in the controller's
own awake time: the caller checks every `check_period`, so a longer gap between two calls means the controller
itself did not run (a process stalled by a loaded machine, or stopped) and could not have heard the sensors;
that time (beyond one check period) is not counted as their silence, and the messages queued meanwhile are
read before anyone is called silent.

When good samples return, the estimates resume from where they were (rejected samples never ran the law).
The backward differences of Remark 1 would otherwise span the gap as if it were one period and give a
derivative n times too large after n missed periods: `bridge_gap` rewrites the law's history so that the
first difference after a gap is the mean rate over the gap, (y_k - y_j) / (t_k - t_j), the backward
difference over the interval actually observed; adaptive_inverse_hil's second difference of p(w) (its
thrust-error regressor, D9) restarts, as at the first samples, because across a gap it has no meaning.
ROS-free: controller_node.py drives it; time is passed in, so the tests inject it.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..errors import ConfigError
from ..tables.layouts import GAINS, STATE
from ..tables.registry import LAW_IDS

SAFE_MODES = ("hold", "ramp")
REASONS = ("nonfinite", "duplicate", "out_of_order", "stale")
# reasons that start an episode of bad input (logged once, reported held on /diagnostics until good input
# returns); a duplicate is the plant's lockstep re-send, answered with the same command: counted only
EPISODE_REASONS = ("nonfinite", "out_of_order", "stale")
# lockstep: a sensor is silent only after this many hil.resend_timeout without a complete sample (the floor of
# guard.stale_timeout there)
LOCKSTEP_RESENDS = 4.0


@dataclass(frozen=True)
class GuardConfig:
    """guard.* parameters: stale_timeout [s, wall], safe_command (hold | ramp), ramp_rate [N/s]."""

    period_ns: int
    stale_timeout: float = 0.2
    safe_command: str = "hold"
    ramp_rate: float = 2.0e5

    def __post_init__(self) -> None:
        if not self.period_ns > 0:
            raise ConfigError(f"guard: sample period must be > 0 ns, got {self.period_ns}")
        if not (math.isfinite(self.stale_timeout) and self.stale_timeout > 0):
            raise ConfigError(f"guard.stale_timeout must be > 0 s (wall time), got {self.stale_timeout}")
        if self.safe_command not in SAFE_MODES:
            raise ConfigError(f"guard.safe_command: unknown mode '{self.safe_command}'; allowed: "
                              f"{', '.join(SAFE_MODES)}")
        if self.safe_command == "ramp" and not (math.isfinite(self.ramp_rate) and self.ramp_rate > 0):
            raise ConfigError(f"guard.ramp_rate must be > 0 N/s with guard.safe_command=ramp, got {self.ramp_rate}")

    @classmethod
    def from_params(cls, params: Mapping, period_ns: int) -> GuardConfig:
        """guard.* of the parameters; in lockstep (hil.mode) the stale timeout is >= LOCKSTEP_RESENDS
        hil.resend_timeout."""
        stale = float(params["guard.stale_timeout"])
        if str(params["hil.mode"]) == "lockstep" and math.isfinite(stale) and stale > 0:
            stale = max(stale, LOCKSTEP_RESENDS * float(params["hil.resend_timeout"]))
        return cls(period_ns, stale, str(params["guard.safe_command"]), float(params["guard.ramp_rate"]))

    @property
    def check_period(self) -> float:
        """How often [s, wall] the caller runs check_stale: four checks per stale_timeout."""
        return self.stale_timeout / 4.0

    def describe(self) -> str:
        safe = "hold the last command" if self.safe_command == "hold" else f"ramp to 0 at {self.ramp_rate:g} N/s"
        return f"input guard: stale after {self.stale_timeout:g} s, safe command: {safe}"


class Verdict(NamedTuple):
    accept: bool
    reason: str  # "ok" or one of REASONS
    gap: int  # accepted: sample periods since the last accepted sample (0: the first; 1: none missed)


@dataclass
class Episode:
    """A run of bad input: why it started, the sample time it started at and the command in force then."""

    reason: str
    start_ns: int
    command: float
    rejected: int = 0


@dataclass
class InputGuard:
    """Accept/reject per complete sample (check), sensor liveness (sensor_seen, check_stale), the safe command.

    The caller answers every sample it is given one command: `check` says whether the law may run; after the
    law ran, `commanded(ns, gamma)` records the command; otherwise `answer(ns)` is the command to send."""

    cfg: GuardConfig
    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(REASONS, 0))
    accepted: int = 0
    safe_answers: int = 0  # samples answered with the safe command (bad input, or in place of a stale one)
    episodes: int = 0
    episode: Episode | None = None
    last_accepted_ns: int = -1
    last_answered_ns: int = -1
    last_good_command: float = 0.0
    last_command: float = 0.0
    last_complete_wall: float | None = None  # wall time of the last accepted sample (None: none yet)
    sensor_ns: list[int] = field(default_factory=lambda: [-1, -1, -1])  # newest stamp each sensor delivered
    sensor_wall: list[float | None] = field(default_factory=lambda: [None, None, None])  # ... and when
    stale_counted: bool = False  # this silence has been counted (once per stale episode)
    wall_last: float | None = None  # wall time of the last call (awake)
    asleep: float = 0.0  # wall time [s] the controller did not run (gaps between calls beyond a check period)
    stalls: int = 0  # how many such gaps

    def awake(self, now: float) -> float:
        """Wall time `now` less the time the caller was stalled: a gap between two calls longer than two check
        periods is a stall of the controller itself, counted as one check period (what a running one waits)."""
        last, self.wall_last = self.wall_last, now
        if last is not None and now - last > 2.0 * self.cfg.check_period:
            self.asleep += now - last - self.cfg.check_period
            self.stalls += 1
        return now - self.asleep

    # ---- per sample ----
    def check(self, ns: int, y0: float, y1: float, y3: float, now: float) -> Verdict:
        """One complete sample (stamp ns, p(w), p'(w), p'''(w)) at wall time `now`: may it reach the law?"""
        if ns == self.last_answered_ns:
            return self._reject("duplicate", ns)
        if ns < self.last_answered_ns:
            return self._reject("out_of_order", ns)
        if not (math.isfinite(y0) and math.isfinite(y1) and math.isfinite(y3)):
            return self._reject("nonfinite", ns)
        gap = 0 if self.last_accepted_ns < 0 else max(1, round((ns - self.last_accepted_ns) / self.cfg.period_ns))
        self.accepted += 1
        self.last_accepted_ns = ns
        self.last_complete_wall = self.awake(now)
        return Verdict(True, "ok", gap)

    def _reject(self, reason: str, ns: int) -> Verdict:
        self.counts[reason] += 1
        if reason in EPISODE_REASONS:
            self._begin(reason, ns)
        return Verdict(False, reason, 0)

    def _begin(self, reason: str, ns: int) -> bool:
        """Start an episode if none is running; True if this started one."""
        if self.episode is not None:
            return False
        self.episodes += 1
        self.episode = Episode(reason, max(ns, self.last_answered_ns, 0), self.last_command)
        return True

    def commanded(self, ns: int, gamma: float) -> Episode | None:
        """The law ran on an accepted sample and commanded gamma: recorded; returns the episode it ended, if any."""
        ended, self.episode = self.episode, None
        self.stale_counted = False
        self.last_good_command = self.last_command = float(gamma)
        self.last_answered_ns = max(self.last_answered_ns, ns)
        return ended

    def answer(self, ns: int, verdict: Verdict) -> float:
        """The command for a sample the law did not run on: a duplicate or an out-of-order stamp gets the command
        in force (a re-sent sample's own command); bad input or a stale sensor, the safe command at stamp ns."""
        if self.episode is not None and verdict.reason != "duplicate":
            self.episode.rejected += 1
        if verdict.reason in ("duplicate", "out_of_order"):
            return self.last_command
        gamma = self.safe_command(ns)
        self.safe_answers += 1
        self.last_command = gamma
        self.last_answered_ns = max(self.last_answered_ns, ns)
        return gamma

    def safe_command(self, ns: int) -> float:
        """hold: the last good command; ramp: from the command in force when the episode began towards 0 at
        ramp_rate over the sample time elapsed since (0 reached, it stays 0)."""
        if self.cfg.safe_command == "hold" or self.episode is None:
            return self.last_good_command
        g0 = self.episode.command
        elapsed = max(0, ns - self.episode.start_ns) / 1e9
        return math.copysign(max(0.0, abs(g0) - self.cfg.ramp_rate * elapsed), g0)

    # ---- sensor liveness ----
    def sensor_seen(self, index: int, ns: int, now: float) -> None:
        """Sensor `index` (0 displacement, 1 slope, 2 shear) delivered a value stamped ns at wall time now."""
        self.sensor_wall[index] = self.awake(now)
        if ns > self.sensor_ns[index]:
            self.sensor_ns[index] = ns

    def is_stale(self, now: float) -> bool:
        """No accepted sample within stale_timeout of awake time since the last one (never before the first)."""
        since = self.last_complete_wall
        return since is not None and self.awake(now) - since > self.cfg.stale_timeout

    def check_stale(self, now: float, newest_ns: int) -> bool:
        """Called periodically: counts a silence once and starts a stale episode if no other episode runs;
        True when a silence is first seen."""
        if self.stale_counted or not self.is_stale(now):
            return False
        self.stale_counted = True
        self.counts["stale"] += 1
        self._begin("stale", newest_ns)
        return True

    def answerable(self, slot: list) -> bool:
        """While stale, an incomplete sample is answered (safe command) on arrival once every sensor it lacks
        is one that also missed the last answered sample (a dead sensor; not a sibling still in flight)."""
        if not self.stale_counted or all(v is None for v in slot):
            return False
        return all(self.sensor_ns[i] < self.last_answered_ns for i, v in enumerate(slot) if v is None)

    def overdue(self, slot: list, now: float) -> bool:
        """While stale, the periodic check answers an incomplete sample whose missing sensors have said nothing
        for stale_timeout (the first sample of a silence, which `answerable` cannot tell from one in flight)."""
        if not self.stale_counted or all(v is None for v in slot):
            return False
        now = self.awake(now)
        return all(self.sensor_wall[i] is None or now - self.sensor_wall[i] > self.cfg.stale_timeout  # type: ignore[operator]
                   for i, v in enumerate(slot) if v is None)

    def stats(self) -> dict[str, object]:
        """Counters for /diagnostics: guard.<reason>, guard.accepted, guard.episodes, guard.state."""
        out: dict[str, object] = {f"guard.{r}": n for r, n in self.counts.items()}
        out["guard.accepted"] = self.accepted
        out["guard.safe_answers"] = self.safe_answers
        out["guard.episodes"] = self.episodes
        out["guard.stalls"] = self.stalls
        out["guard.state"] = "ok" if self.episode is None else self.episode.reason
        return out


# ---- the backward differences across a gap ----
_S = STATE
_HIL = LAW_IDS["adaptive_inverse_hil"]
_G_W, _G_TS = GAINS["adaptive_inverse_hil"]["w"], GAINS["adaptive_inverse_hil"]["t_slope"]


def bridge_gap(kind: int, gains: np.ndarray, state: np.ndarray, y0: float, y1: float, y3: float, gap: int) -> None:
    """Before the law runs on the first good sample after `gap` sample periods (gap > 1): rewrite its history so
    that each backward difference (y_k - y_prev) / Tc equals the mean rate over the gap, (y_k - y_j) / (gap Tc),
    i.e. y_prev := y_k - (y_k - y_j) / gap (the value at t_k-1 on the line from the last good sample y_j to y_k).

    adaptive_inverse_hil: the complementary slope's history likewise (its new value estimated from the filter
    state, which moves by ~Tc / t_slope per sample), and the second difference of p(w) restarts (samples = 0:
    the thrust-error regressor (18') waits two samples, as at the start). The low-pass filters hold their state
    over the gap; the estimates and the inverse's state are untouched: they resume from where they were."""
    if gap <= 1 or state[_S["init"]] == 0.0:
        return
    for slot, y in ((_S["y0_prev"], y0), (_S["y1_prev"], y1), (_S["y3_prev"], y3)):
        state[slot] = y - (y - state[slot]) / gap
    if kind == _HIL:
        w, t_slope = gains[_G_W], gains[_G_TS]
        y1c = y0 / w + state[_S["y1c"]] if t_slope > 0.0 else y1
        state[_S["y1c_prev"]] = y1c - (y1c - state[_S["y1c_prev"]]) / gap
        state[_S["samples"]] = 0.0
