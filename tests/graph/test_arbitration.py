"""The command path in a running realtime graph (plant, backlash_actuator, controller: three processes, the
controller signing with the run's key): forgers of every kind publish 1e9 N on /riser/command, and the thrust
checked from a subscriber follows only the controller's commands (`replay`): every applied thrust is the true
backlash of a command the controller signed, or the thrust in force (or a watchdog zero), never a forger's.
The intruders are named on /diagnostics (ERROR); the refused commands are counted there."""
from __future__ import annotations

import copy
import itertools
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import params_with
from rosutil import node_cmd, ros_env, start, stop, wait_for
from riser_core.plant.actuator import Actuator
from riser_core.params import merge, to_ros_yaml
from riser_msgs_py import command_auth as auth

rclpy = pytest.importorskip("rclpy")  # pinned in the lock; the ROS tests of this repository need it

ROGUE = [sys.executable, str(Path(__file__).resolve().parents[1] / "support" / "rogue_publisher.py")]
FORCE = 1.0e9  # every forger sends FORCE + its own index [N]: the probe tells their commands apart
_domains = itertools.count()


def arbitration_env(tmp) -> dict:
    """ros_env on this file's own domains (220-224)."""
    env = ros_env(tmp)
    env["ROS_DOMAIN_ID"] = str(220 + (os.getpid() + next(_domains)) % 5)
    return env


def replay(thrust: list[tuple[int, float]], commanded: dict[int, float], actuator: Actuator) -> list[str]:
    """Explain every /riser/thrust message in order: "moved"/"applied" = the backlash (4) applied to the
    controller's command of its stamp (changing the thrust or not), "held" = the thrust in force again (a
    re-answer), "zero" = a watchdog zero (the play restarts). Anything else (a forger's 1e9 N through the play)
    fails."""
    labels = []
    prev = 0.0
    for ns, tau in thrust:
        gamma = commanded.get(ns)
        if gamma is not None:
            trial = copy.deepcopy(actuator)
            if tau == trial.update(gamma):
                actuator.update(gamma)
                labels.append("moved" if tau != prev else "applied")
                prev = tau
                continue
        if tau == prev:
            labels.append("held")
        elif tau == 0.0:
            actuator.reset()
            labels.append("zero")
            prev = 0.0
        else:
            raise AssertionError(f"thrust {tau!r} N at stamp {ns} follows no command of the controller "
                                 f"(commanded {gamma!r}, in force {prev!r})")
    return labels


def genuine(msg, key: bytes) -> bool:
    """The controller's own command (or a copy of it): its tag verifies with the run's key."""
    return auth.Verifier(key, clock=lambda: 0).check(msg) == auth.OK


class Graph:
    """plant + backlash_actuator + controller as processes, signed with a fresh key, and a probe node that
    records /riser/command (with whether each verifies), /riser/thrust and the actuator's /diagnostics."""

    def __init__(self, tmp: Path, env: dict) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import WrenchStamped
        from rclpy.node import Node

        from riser_msgs_py import contract as c
        from riser_msgs_py import convert as cv
        from riser_msgs_py import diagnostics as dg
        from riser_msgs_py.node_utils import make_executor

        self.tmp, self.env, self.dg = tmp, env, dg
        self.key_file = auth.create_key_file(tmp / "command.key")
        self.key = auth.load_key(self.key_file)
        self.params = merge(params_with("control.controller=adaptive_inverse_sd", "control.period=0.01",
                                        "hil.mode=realtime"),
                            {"hil.duration": 0.0, "hil.command_key": str(self.key_file)}, "test")
        self.pfile = tmp / "params.yaml"  # paper thruster: no limits, so 1e9 N would show as ~1e9 N
        self.pfile.write_text(to_ros_yaml(self.params))
        rclpy.init(domain_id=int(env["ROS_DOMAIN_ID"]))
        self.node = Node("thrust_probe")
        self.commands: list[tuple[int, float, str, bool]] = []  # stamp, gamma, frame_id, verifies
        self.thrust: list[tuple[int, float]] = []
        self.diags: list[dict] = []
        # the probe must see every message: a history far deeper than a stall of this (loaded) process can fill
        qos = copy.copy(c.QOS_CONTROL)
        qos.depth = 100_000
        self.node.create_subscription(WrenchStamped, c.COMMAND, lambda m: self.commands.append(
            (*cv.read_wrench(m), m.header.frame_id, genuine(m, self.key))), qos)
        self.node.create_subscription(WrenchStamped, c.THRUST, lambda m: self.thrust.append(cv.read_wrench(m)), qos)
        self.node.create_subscription(DiagnosticArray, dg.DIAGNOSTICS, lambda m: self.diags.extend(
            dg.read_status(s) for s in m.status if s.name == "backlash_actuator"), dg.QOS_DIAGNOSTICS)
        self.ex = make_executor()
        self.ex.add_node(self.node)
        self.procs: dict[str, subprocess.Popen] = {}
        self.extra: list[subprocess.Popen] = []

    def spin(self) -> None:
        """Take every message that is ready (spin_once runs one callback: at 300 messages/s and a predicate over
        the whole record between two spins, a loaded probe would fall behind the graph)."""
        self.ex.spin_once(timeout_sec=0.05)
        for _ in range(2000):
            n = len(self.commands) + len(self.thrust) + len(self.diags)
            self.ex.spin_once(timeout_sec=0.0)
            if len(self.commands) + len(self.thrust) + len(self.diags) == n:
                break

    def start_nodes(self) -> None:
        self.procs["plant"] = start(node_cmd("riser_plant.plant_node", self.pfile), self.env, self.tmp / "plant.log")
        self.start_actuator("act.log")
        self.procs["controller"] = start(node_cmd("riser_controller.controller_node", self.pfile), self.env,
                                         self.tmp / "ctrl.log")

    def start_actuator(self, log: str) -> None:
        self.procs["actuator"] = start(node_cmd("riser_plant.drivers.backlash_actuator", self.pfile, "-p", "use_sim_time:=true"),
                                       self.env, self.tmp / log)

    def rogue(self, name: str, frame: str, *extra: str) -> subprocess.Popen:
        proc = start(ROGUE + [name, frame, str(FORCE + len(self.extra)), *extra], self.env, self.tmp / f"{name}.log")
        proc.force = FORCE + len(self.extra)  # type: ignore[attr-defined]
        self.extra.append(proc)
        return proc

    def wait(self, predicate, timeout: float, what: str) -> None:
        for name, p in self.procs.items():
            assert p.poll() is None, f"{name} ended early: {(self.tmp / 'act.log').read_text()[-2000:]}"
        assert wait_for(predicate, timeout, self.spin), f"{what} within {timeout:g} s"

    def refused(self) -> int:
        """The actuator's count of refused (unauthenticated) commands in its latest report."""
        return int(self.diags[-1]["values"].get("commands_unauthenticated", 0)) if self.diags else 0

    def forger_runs(self, proc: subprocess.Popen, name: str, n: int = 50, named: bool = False,
                    reported=None) -> None:
        """Keep a forger until `n` of its 1e9 N commands have gone out, the actuator has refused `n` more (so
        they reached it: its subscription is volatile, a forger it has not matched yet sends it nothing) and,
        with `named`, has named it on /diagnostics (or a report satisfies `reported`)."""
        seen = len(self.diags)  # two fresh reports: the refusals of a forger stopped before are all counted
        self.wait(lambda: len(self.diags) >= seen + 2, 30, "two /diagnostics reports of the actuator")
        at, before = len(self.commands), self.refused()
        self.wait(lambda: sum(cmd[1] == proc.force for cmd in self.commands[at:]) >= n, 60,
                  f"{n} commands of {name}: {(self.tmp / f'{name}.log').read_text()[-1000:]}")
        self.wait(lambda: self.refused() >= before + n, 60, f"{n} commands of {name} refused by the actuator")
        if named:
            self.wait(lambda: any(d["level"] == self.dg.ERROR and d["values"].get("intruder.foreign") == f"/{name}"
                                  for d in self.diags), 30, f"the actuator naming /{name} on /diagnostics")
        if reported is not None:
            self.wait(lambda: any(reported(d) for d in self.diags), 30, f"the actuator reporting {name}")
        stop(proc)

    def drain_thrust(self, idle_spins: int = 50, longest: float = 30.0) -> None:
        """Spin until `idle_spins` spins in a row bring no /riser/thrust message (no driver is publishing)."""
        deadline, idle, n = time.monotonic() + longest, 0, len(self.thrust)
        while idle < idle_spins:
            assert time.monotonic() < deadline, f"/riser/thrust still arriving after {longest:g} s"
            self.ex.spin_once(timeout_sec=0.01)
            idle, n = (idle + 1, n) if len(self.thrust) == n else (0, len(self.thrust))

    def moving(self, n: int = 100) -> None:
        after = len(self.thrust)
        self.wait(lambda: len(self.thrust) > after + n, 60, f"{n} more thrust messages")

    def close(self) -> None:
        stop(*self.extra, *self.procs.values())
        self.ex.shutdown()
        self.node.destroy_node()
        rclpy.shutdown()

    def check(self, start: int = 0, end: int | None = None) -> list[str]:
        """The oracle on thrust[start:end] (a driver process's messages, its play starting at zero): the thrust
        follows only the controller's (verifying) commands; no 1e9 N anywhere.

        The probe hears a command and the thrust answering it on two topics from two writers, in no set order:
        on a loaded machine the last thrust can arrive before its command. So the oracle first waits for a
        verifying command stamped at or after the last thrust it judges; one writer's reliable samples arrive
        in order, so every earlier command of the controller is in the record then."""
        end = len(self.thrust) if end is None else end
        last = self.thrust[end - 1][0]
        self.wait(lambda: any(ok and ns >= last for ns, _, _, ok in reversed(self.commands)), 30,
                  f"a command of the controller stamped at or after the last thrust judged ({last} ns)")
        commanded = {ns: gamma for ns, gamma, _, ok in self.commands if ok}
        assert all(gamma < FORCE for gamma in commanded.values())
        labels = replay(self.thrust[start:end], commanded, Actuator.from_params(self.params))
        assert max(abs(tau) for _, tau in self.thrust) < 0.1 * FORCE
        return labels

    def log(self, name: str = "act.log") -> str:
        return (self.tmp / name).read_text()


@pytest.fixture
def graph(tmp_path):
    g = Graph(tmp_path, arbitration_env(tmp_path))
    try:
        yield g
    finally:
        g.close()


def test_a_rogue_publisher_never_moves_the_thruster_in_a_realtime_graph(graph):
    """A stray publisher under its own name, then one naming the controller in frame_id, each answering every
    sample's stamp with 1e9 N: refused (unsigned), reported as intruders, the controller obeyed throughout."""
    graph.start_nodes()
    graph.wait(lambda: len(graph.thrust) > 100, 90, f"thrust for 1 s: {graph.log('plant.log')[-2000:]}")
    graph.forger_runs(graph.rogue("rogue", "rogue"), "rogue", named=True)
    graph.forger_runs(graph.rogue("imposter", "controller"), "imposter", named=True)
    graph.moving()
    graph.wait(lambda: graph.diags[-1]["values"].get("intruder.foreign") == "none", 30, "the intruders gone")
    labels = graph.check()
    assert labels.count("moved") > 10, labels  # the controller moved it all along, forgers present or not
    assert sum(gamma >= FORCE for _, gamma, _, ok in graph.commands if not ok) >= 100
    log = graph.log()
    for name in ("rogue", "imposter"):
        assert (f"intruder: a second publisher on /riser/command: node '/{name}' (not the command source "
                f"'/controller')") in log
        assert any(d["level"] == graph.dg.ERROR and d["values"].get("intruder.foreign") == f"/{name}"
                   for d in graph.diags), name
    assert "refused a command claiming 'rogue': unsigned" in log
    assert "refused a command claiming 'controller': unsigned" in log
    values = graph.diags[-1]["values"]
    assert values["intruder.intrusions"] == "2" and int(values["unauthenticated.unsigned"]) >= 100
    assert values["authentication"] == "on"
    assert "Traceback" not in log and "Exception in" not in log


def test_a_spoofer_already_publishing_before_the_graph_starts_never_moves_it_nor_denies_the_controller(graph):
    """The start-up race: a spoofer naming the controller is publishing before plant, actuator and controller
    exist. The actuator decides on the tag alone, so the controller moves the thruster from its first command
    and the spoofer never does (the graph check only names it)."""
    spoofer = graph.rogue("spoofer", "controller")
    graph.wait(lambda: any(i.node_name == "spoofer" for i in graph.node.get_publishers_info_by_topic("/riser/command")),
               60, "the spoofer in the graph")
    graph.start_nodes()
    graph.wait(lambda: sum(cmd[1] == spoofer.force for cmd in graph.commands) >= 100, 90,
               f"100 spoofed commands: {graph.log('spoofer.log')[-1000:]}")
    graph.wait(lambda: len(graph.thrust) > 200, 60, "200 thrust messages")
    # named while present: the 1 Hz report names it only once discovery has named its node
    graph.wait(lambda: any(d["values"].get("intruder.foreign") == "/spoofer" and d["level"] == graph.dg.ERROR
                           for d in graph.diags), 30, "the actuator naming /spoofer on /diagnostics")
    stop(spoofer)
    labels = graph.check()
    assert labels.count("moved") > 10, labels  # not denied: the controller drives the thruster


def test_forged_signatures_and_a_replayed_bag_never_move_the_thruster(graph, tmp_path):
    """Mid-run, in turn: a node started as `controller` (-r __node:=controller) sending unsigned commands; one
    signing with another key; one signing with the run's key and flipping one bit of each tag; then the
    recorded /riser/command of a bag of this very run (valid tags, old freshness) played back into the graph."""
    from riser_plant.bringup.recording import start_recorder

    other = auth.create_key_file(tmp_path / "other.key")
    graph.start_nodes()
    graph.wait(lambda: len(graph.thrust) > 100, 90, f"thrust for 1 s: {graph.log('plant.log')[-2000:]}")
    recorder = start_recorder(tmp_path / "bag", tmp_path, graph.env, topics=["/riser/command"],
                              params_file=graph.pfile)
    graph.moving(200)
    recorder.stop()
    graph.forger_runs(graph.rogue("namesake", "controller", "--ros-args", "-r", "__node:=controller"), "namesake",
                      reported=lambda d: "2 publishers named '/controller'" in d["message"]
                      or d["values"].get("intruder.source_endpoints") == "2")
    graph.forger_runs(graph.rogue("wrongkey", "controller", "--key", str(other)), "wrongkey")
    graph.forger_runs(graph.rogue("bitflip", "controller", "--key", str(graph.key_file), "--flip"), "bitflip")
    at = len(graph.commands)
    player = start(node_cmd("riser_plant.bagtools.player_node", None, "-p", f"bag:={tmp_path / 'bag'}",
                            "-p", "topics:=['/riser/command']"), graph.env, tmp_path / "player.log")
    graph.extra.append(player)
    graph.wait(lambda: player.poll() is not None, 60, f"the end of the replay: {(tmp_path / 'player.log').read_text()}")
    replayed = [cmd for cmd in graph.commands[at:] if cmd[3] and cmd[0] < graph.thrust[-1][0] - 10**9]
    assert len(replayed) >= 100, len(replayed)  # the bag's genuine commands did arrive, a second or more old
    graph.moving()
    labels = graph.check()
    assert labels.count("moved") > 10, labels
    graph.wait(lambda: int(graph.diags[-1]["values"].get("unauthenticated.stale", 0)) >= 100, 30,
               f"the actuator reporting >= 100 stale commands refused: {graph.diags[-1:]}")  # the replay
    values = graph.diags[-1]["values"]
    assert int(values["unauthenticated.unsigned"]) >= 50  # the namesake
    assert int(values["unauthenticated.bad_tag"]) >= 100  # the wrong key and the flipped bit
    log = graph.log()
    assert "refused a command claiming 'controller': bad_tag" in log
    assert "refused a command claiming 'controller': stale" in log
    assert any("2 publishers named '/controller'" in d["message"] or d["values"].get("intruder.source_endpoints") == "2"
               for d in graph.diags)  # the namesake was seen beside the controller


def test_a_driver_killed_and_restarted_mid_run_applies_nothing_older_than_its_activation(graph, tmp_path):
    """SIGKILL of backlash_actuator mid-run; the plant runs on; the restarted driver joins the live graph and
    applies only commands stamped after its start (no history from DDS, no replay of the commands it missed);
    then a bag of commands recorded before the kill is played at it and refused as stale."""
    from riser_plant.bringup.recording import start_recorder

    graph.start_nodes()
    graph.wait(lambda: len(graph.thrust) > 100, 90, f"thrust for 1 s: {graph.log('plant.log')[-2000:]}")
    recorder = start_recorder(tmp_path / "bag", tmp_path, graph.env, topics=["/riser/command"],
                              params_file=graph.pfile)
    graph.moving(200)
    recorder.stop()
    killed = graph.procs.pop("actuator")
    killed.send_signal(signal.SIGKILL)
    killed.wait(timeout=10)
    commands_at = len(graph.commands)
    graph.wait(lambda: len(graph.commands) > commands_at + 100, 60,
               "the controller answering samples while the driver is down")
    graph.drain_thrust()  # the probe has taken in every message of the dead driver (they queue while it waits)
    killed_at = len(graph.thrust)
    newest = max(ns for ns, *_ in graph.commands)  # a command stamped before the restart
    graph.start_actuator("act2.log")
    graph.moving(200)
    restarted = graph.thrust[killed_at:]
    assert restarted and all(ns > newest for ns, tau in restarted if tau != 0.0), \
        [s for s in restarted if s[0] <= newest][:5]  # no command of the time it was down was applied
    at = len(graph.commands)
    player = start(node_cmd("riser_plant.bagtools.player_node", None, "-p", f"bag:={tmp_path / 'bag'}",
                            "-p", "topics:=['/riser/command']"), graph.env, tmp_path / "player.log")
    graph.extra.append(player)
    graph.wait(lambda: player.poll() is not None, 60, f"the end of the replay: {(tmp_path / 'player.log').read_text()}")
    assert sum(1 for cmd in graph.commands[at:] if cmd[3]) >= 100
    graph.moving()
    graph.check(0, killed_at)
    labels = graph.check(killed_at)  # the restarted driver's play starts at zero
    assert labels.count("moved") > 10, labels
    graph.wait(lambda: int(graph.diags[-1]["values"].get("unauthenticated.stale", 0)) >= 100, 30,
               f"the restarted actuator reporting >= 100 stale commands refused: {graph.diags[-1:]}")
    assert "Traceback" not in graph.log("act2.log")
