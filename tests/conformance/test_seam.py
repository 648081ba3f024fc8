"""The actuator seam's conformance suite: what any thruster driver must do (riser_msgs_py/contract.py).

Run against every implementation of conftest.py (backlash_actuator; modbus_thruster with a running
riser-thruster-emulator; a third-party driver through RISER_SEAM_DRIVER / RISER_SEAM_NODE), each as real
processes on its own ROS domain. The tests run in file order on one process per implementation (the
lifecycle is walked from unconfigured to finalized); stamps only grow across them. The expected thrust is
the play operator (4) with paper.yaml's true backlash (varrho = 1, B = 3e6 N, no limits), written out here.

    pytest tests/conformance                         both implementations
    RISER_SEAM_DRIVER="cmd --ros-args --params-file {params}" RISER_SEAM_NODE=name pytest tests/conformance
"""
from __future__ import annotations

import math
import time

import pytest
from lifecycle_msgs.msg import Transition

from seam_harness import B, WATCHDOG


def play(prev: float, gamma: float) -> float:
    """(4) with varrho = 1: the exact play operator, clamp(prev, gamma - B, gamma + B)."""
    return min(max(prev, gamma - B), gamma + B)


def near(value: float, expected: float) -> bool:
    return value == pytest.approx(expected, rel=1e-6, abs=1.0)  # float32 on a fieldbus: 7 digits


def test_configure_and_activate_through_the_lifecycle_services(seam):
    assert seam.state() == "unconfigured"
    assert seam.transition(Transition.TRANSITION_CONFIGURE) and seam.state() == "inactive"
    assert seam.wait(seam.connected, 60), "THRUST publisher or COMMAND subscription not matched after configure"
    ignored = seam.stamp()
    seam.send(5.0e6, ignored)  # inactive: dropped (applied, it would leave the play at 2e6)
    assert seam.transition(Transition.TRANSITION_ACTIVATE) and seam.state() == "active"
    assert near(seam.command(0.0)[1], play(0.0, 0.0))  # 0 from a thruster at rest; 2e6 after the 5e6
    assert ignored not in [ns for ns, _ in seam.thrust]


def test_the_thrust_reported_is_the_thrust_delivered_not_the_command(seam):
    seam.ensure_active()
    seam.fresh()
    tau, answers = 0.0, []
    for gamma in (2.0e6, 4.0e6, 5.0e6, 0.0, -4.0e6, -1.0e6, 6.5e6):  # 2e6: inside the play from rest -> 0
        tau = play(tau, gamma)
        answers.append((gamma, tau, seam.command(gamma)[1]))
    assert [a[1] for a in answers] == [0.0, 1.0e6, 2.0e6, 2.0e6, -1.0e6, -1.0e6, 3.5e6]  # the model above
    assert all(near(got, want) for _, want, got in answers), answers


def test_one_thrust_per_command_with_the_commands_stamp(seam):
    """Back to back for three watchdog periods (the stimulus must outlast the timeout; nothing is asserted on
    time): every command answered exactly once, with its stamp, in order, no watchdog zero in between."""
    seam.ensure_active()
    seam.fresh()
    first = len(seam.thrust)
    stamps, tau, expected = [], 0.0, []
    end = time.monotonic() + 3 * WATCHDOG
    k = 0
    while time.monotonic() < end or k < 40:
        k += 1
        gamma = 4.0e6 * math.sin(0.3 * k) + 1.0e6
        tau = play(tau, gamma)
        expected.append(tau)
        ns, got = seam.command(gamma)
        stamps.append(ns)
    last = seam.command(0.0)[0]  # one more answer: everything before it has arrived
    got = seam.thrust[first:seam.thrust.index(next(t for t in seam.thrust[first:] if t[0] == last))]
    assert [ns for ns, _ in got] == stamps, "not exactly one THRUST per COMMAND, with its stamp, in order"
    assert all(near(g, e) for (_, g), e in zip(got, expected))
    assert len(set(expected)) > 10  # the play moved both ways: the check is not trivial


def test_a_resent_stamp_is_answered_without_being_applied_twice(seam):
    seam.ensure_active()
    seam.fresh()
    ns, tau = seam.command(4.0e6)
    assert near(tau, 1.0e6)
    again = seam.command(-4.0e6, ns=ns)  # same stamp: answered with the thrust in force, not applied
    assert again[0] == ns and near(again[1], 1.0e6)
    assert near(seam.command(0.0)[1], 1.0e6)  # had -4e6 been applied: -1e6
    assert [t[0] for t in seam.thrust].count(ns) == 2


def test_a_stale_stamp_is_answered_without_being_applied(seam):
    seam.ensure_active()
    seam.fresh()
    old = seam.stamp()
    ns, tau = seam.command(4.0e6)
    assert near(tau, 1.0e6)
    stale = seam.command(-4.0e6, ns=old)  # older than the last applied
    assert stale[0] == old and near(stale[1], 1.0e6)
    assert near(seam.command(0.0)[1], 1.0e6)


def test_nan_and_inf_commands_are_refused_counted_and_answered_with_the_thrust_in_force(seam):
    seam.ensure_active()
    seam.fresh()
    assert near(seam.command(4.0e6)[1], 1.0e6)
    ns = seam.stamp()
    for bad in (math.nan, math.inf, -math.inf):
        got = seam.command(bad, ns=ns)
        assert got[0] == ns and near(got[1], 1.0e6), f"{bad}: answered {got}"
    assert near(seam.command(-4.0e6, ns=ns)[1], -1.0e6)  # the refused stamp was not consumed: now applied
    assert seam.wait(lambda: any(int(d["values"].get("commands_refused", 0)) == 3 for d in seam.diag), 30), \
        f"/diagnostics of {seam.impl.node_name} never reported commands_refused = 3: {seam.diag[-1:]}"


def forged(seam, gamma: float, ns: int, how: str):
    """A command for (gamma, ns) that must not move the thruster: unsigned, signed with another key, or signed
    with the suite's key and one bit of its tag flipped (right length)."""
    from riser_msgs_py import command_auth

    msg = seam.cv.wrench_msg(gamma, ns)
    if how == "unsigned":
        msg.header.frame_id = "controller"
    elif how == "wrong key":
        command_auth.Signer(bytes(range(32)), "controller").sign(msg)
    else:
        seam.signer.sign(msg)
        name, _, proof = msg.header.frame_id.partition("#")
        link, fresh, tag = proof.split(".")
        msg.header.frame_id = f"{name}#{link}.{fresh}.{(int(tag, 16) ^ 1 << 20):012x}"
    return msg


def test_unsigned_forged_and_replayed_commands_are_not_applied_not_answered_and_counted(seam):
    """A command whose tag does not verify (no tag, another key, one bit flipped), or an exact copy of one
    already accepted (its freshness value is not newer), is refused: not applied, never answered (its stamp
    does not reach /riser/thrust), counted on /diagnostics as commands_unauthenticated."""
    seam.ensure_active()
    seam.fresh()
    first = seam.signed(4.0e6, seam.stamp())
    at = seam.send_msg(first)
    assert seam.wait(lambda: any(t[0] == seam.cv.read_wrench(first)[0] for t in seam.thrust[at:]))
    before = max((int(d["values"].get("commands_unauthenticated", 0)) for d in seam.diag[-1:]), default=0)
    refused = []
    for how in ("unsigned", "wrong key", "one bit flipped"):
        ns = seam.stamp()
        refused.append(ns)
        seam.send_msg(forged(seam, -4.0e6, ns, how))
    seam.send_msg(first)  # the accepted command again, byte for byte (a replay: its freshness is not newer)
    assert near(seam.command(0.0)[1], 1.0e6)  # had any -4e6 been applied: -1e6
    assert not set(refused) & {ns for ns, _ in seam.thrust}, "a refused command was answered"
    assert [ns for ns, _ in seam.thrust].count(seam.cv.read_wrench(first)[0]) == 1, "the replayed copy was answered"
    assert seam.wait(lambda: any(int(d["values"].get("commands_unauthenticated", 0)) >= before + 4
                                 for d in seam.diag), 30), \
        f"/diagnostics of {seam.impl.node_name} never counted the 4 refused commands: {seam.diag[-1:]}"


def test_a_command_signed_before_the_drivers_activation_is_not_applied(seam):
    """A (re)activated driver takes no history: a command signed while it was active before, delivered after
    deactivate + activate, is refused."""
    seam.ensure_active()
    seam.fresh()
    old = seam.signed(-4.0e6, seam.stamp())
    assert seam.transition(Transition.TRANSITION_DEACTIVATE) and seam.transition(Transition.TRANSITION_ACTIVATE)
    assert seam.wait(seam.connected, 60)
    seam.send_msg(old)
    assert near(seam.command(-2.0e6)[1], 0.0)  # from rest; had the old -4e6 been applied: -1e6
    assert seam.cv.read_wrench(old)[0] not in {ns for ns, _ in seam.thrust}


def test_the_watchdog_stops_the_thruster_and_commands_recover(seam):
    seam.ensure_active()
    assert near(seam.command(4.0e6)[1], 1.0e6)
    at = len(seam.thrust)
    assert seam.wait(lambda: sum(map(seam.is_watchdog, seam.thrust[at:])) >= 2, 20 * WATCHDOG + 20)
    zeros = [t for t in seam.thrust[at:] if seam.is_watchdog(t)]
    assert all(v == 0.0 for _, v in zeros)
    assert zeros[1][0] - zeros[0][0] >= WATCHDOG * 1e9 * 0.99, zeros  # once per timeout (its own clock)
    assert near(seam.command(2.0e6)[1], 0.0)  # the play restarted from zero: from 1e6 it would hold 1e6


def test_the_watchdog_zero_is_stamped_after_the_newest_command_even_with_the_clock_behind_it(seam):
    """A driver's clock (ROS time: /clock in a graph) may lag the plant's on a loaded machine, so a command can
    carry a stamp its clock has not reached; the watchdog's zero after it is still stamped after it (a plant
    orders thrust reports by stamp: a zero stamped before the last command is an old report to it, and the
    last thrust stays applied). Here 2e9 s, past the system time the suite's driver runs on; the stamps of
    the tests after this one continue above it."""
    seam.ensure_active()
    ahead = 2_000_000_000 * 1_000_000_000
    assert time.time_ns() < ahead
    seam.ms = ahead // 1_000_000 - 1
    ns, tau = seam.command(4.0e6)
    assert ns == ahead and near(tau, 1.0e6)
    at = len(seam.thrust)
    assert seam.wait(lambda: any(seam.is_watchdog(t) for t in seam.thrust[at:]), 20 * WATCHDOG + 20)
    zero = next(t for t in seam.thrust[at:] if seam.is_watchdog(t))
    assert zero[1] == 0.0 and zero[0] > ahead, (zero, ahead)


def test_a_lost_drive_ends_in_on_error_with_zero_thrust_and_can_be_configured_again(seam):
    if not seam.impl.breakable:
        why = ("a simulated thruster has no hardware that can fail, so no transition reaches on_error"
               if seam.impl.name == "backlash_actuator" else
               "the suite cannot break a third-party driver's hardware: check its on_error on the real drive")
        pytest.skip(f"{seam.impl.name}: {why}")
    assert near(seam.command(4.0e6)[1], 1.0e6)
    seam.impl.break_hardware()
    assert seam.command(4.0e6)[1] == 0.0  # the link is down: zero reported, the run goes on
    assert seam.wait(lambda: seam.state() == "unconfigured", 20 * WATCHDOG + 30), "on_error did not end unconfigured"
    assert seam.wait(lambda: any(d["level"] == 2 for d in seam.diag), 30), seam.diag[-1:]
    seam.impl.repair_hardware()
    assert seam.wait(seam.disconnected, 30), "COMMAND subscription or THRUST publisher left after on_error"
    assert seam.transition(Transition.TRANSITION_CONFIGURE) and seam.transition(Transition.TRANSITION_ACTIVATE)
    assert seam.wait(seam.connected, 60), "THRUST publisher or COMMAND subscription not matched after configure"
    assert near(seam.command(4.0e6)[1], 1.0e6)  # a new drive: from rest


def test_deactivate_cleanup_configure_and_shutdown(seam):
    if seam.state() != "active":
        assert seam.transition(Transition.TRANSITION_ACTIVATE)
    assert near(seam.command(4.0e6)[1], 1.0e6)
    assert seam.transition(Transition.TRANSITION_DEACTIVATE) and seam.state() == "inactive"
    ignored = seam.stamp()
    seam.send(5.0e6, ignored)
    assert seam.transition(Transition.TRANSITION_ACTIVATE)
    assert near(seam.command(0.0)[1], 0.0)  # deactivate stopped the thruster; applied, 5e6 would leave 2e6
    assert ignored not in [ns for ns, _ in seam.thrust]
    assert seam.transition(Transition.TRANSITION_DEACTIVATE)
    assert seam.transition(Transition.TRANSITION_CLEANUP) and seam.state() == "unconfigured"
    assert seam.wait(seam.disconnected, 30), "THRUST still published or COMMAND still subscribed after cleanup"
    assert seam.transition(Transition.TRANSITION_CONFIGURE) and seam.transition(Transition.TRANSITION_ACTIVATE)
    assert seam.wait(seam.connected, 60)
    assert near(seam.command(4.0e6)[1], 1.0e6)
    assert seam.transition(Transition.TRANSITION_ACTIVE_SHUTDOWN) and seam.state() == "finalized"
