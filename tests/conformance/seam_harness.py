"""The conformance suite's harness: one actuator implementation as real processes, and a probe node that
commands it on /riser/command, reads /riser/thrust and /diagnostics and drives its lifecycle services.

Implementations: `backlash_actuator`, `modbus_thruster` (with a riser-thruster-emulator process), and a
third-party driver named by two environment variables:

    RISER_SEAM_DRIVER="my_driver --ros-args --params-file {params}"   the command that starts it ({params}:
                                                                       the suite's ROS parameter file)
    RISER_SEAM_NODE=my_driver                                          its node name (lifecycle services)

The suite's parameters: paper.yaml with hil.mode = realtime (a driver's watchdog acts only there: the mode of
every graph with hardware in it), hil.watchdog_timeout = WATCHDOG, hil.autostart = false (the suite
drives the lifecycle), hil.command_key = a fresh key file of the suite (the probe signs every command with it,
riser_msgs_py.command_auth, and the driver must verify it), a drive-side timeout equal to the watchdog, and a generous I/O budget for a driver
(modbus.io_budget = 0.5 s: the suite checks values, not timing; bench/modbus.py measures the timing).
"""
from __future__ import annotations

import os
import shlex
import signal
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

from helpers import params_with
from rosutil import start, stop, wait_for
from riser_core.params import load_params, merge, to_ros_yaml

# [s] hil.watchdog_timeout (and modbus.drive_timeout) of the suite: each test sends its commands one after the
# other, every one answered before the next, and a stall of the probe or the driver longer than this between two
# commands zeroes the thrust and restarts the play (a loaded 2-core machine stalls a process for half a second)
WATCHDOG = 1.0
RECONNECT = 2.0  # [s] modbus.reconnect_timeout of the suite
SOURCE = "controller"  # hil.command_source: the probe is the configured command source (node name, signer)
B = 3.0e6  # paper.yaml's true backlash crossing [N] (backlash.varrho = 1, no thruster limits)
_BASE = int(os.environ.get("RISER_SEAM_DOMAIN", "140"))  # bench/mutants.py gives each trial its own
DOMAINS = {"backlash_actuator": _BASE, "modbus_thruster": _BASE + 1, "third_party": _BASE + 2}


def suite_params(**extra) -> dict:
    return merge(params_with(), {"hil.mode": "realtime", "hil.watchdog_timeout": WATCHDOG, "hil.autostart": False,
                                 "modbus.drive_timeout": WATCHDOG, "modbus.reconnect_timeout": RECONNECT,
                                 "modbus.backoff_max": 0.2, "modbus.io_budget": 0.5, **extra}, "conformance suite")


def seam_env(tmp: Path, domain: int) -> dict:
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_LOG_DIR=str(tmp / "roslog"))
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


def start_emulator(params_file: Path, env: dict, log: Path, port: int = 0) -> tuple[subprocess.Popen, int]:
    """A riser-thruster-emulator process and the port it listens on."""
    from riser_plant.drivers.modbus.bringup import emulator_command, wait_listening

    proc = start(emulator_command(params_file, port), env, log)
    address = wait_listening(log, proc, timeout=60)
    return proc, int(address.rpartition(":")[2])


@dataclass
class Implementation:
    """How to start one implementation, and (for a driver with hardware) how to break and repair it."""

    name: str
    node_name: str
    procs: list = field(default_factory=list)
    emulator: subprocess.Popen | None = None
    port: int = 0
    key_file: Path | None = None  # hil.command_key of the suite's parameters

    def start(self, tmp: Path, env: dict, params_file: Path) -> None:
        if self.name == "backlash_actuator":
            cmd = [sys.executable, "-m", "riser_plant.drivers.backlash_actuator", "--ros-args", "--params-file", str(params_file)]
        elif self.name == "modbus_thruster":
            self.emulator, self.port = start_emulator(params_file, env, tmp / "emulator.log")
            self.procs.append(self.emulator)
            params_file.write_text(to_ros_yaml(merge(load_params([params_file]),
                                                     {"modbus.address": f"127.0.0.1:{self.port}"}, "suite")))
            cmd = [sys.executable, "-m", "riser_plant.drivers.modbus.thruster", "--ros-args", "--params-file", str(params_file)]
        else:
            cmd = shlex.split(os.environ["RISER_SEAM_DRIVER"].format(params=params_file))
        self.procs.append(start(cmd, env, tmp / f"{self.name}.log"))
        self.tmp, self.env, self.params_file = tmp, env, params_file

    @property
    def breakable(self) -> bool:
        return self.name == "modbus_thruster"

    def break_hardware(self) -> None:
        """The drive dies (SIGKILL by PID)."""
        assert self.emulator is not None
        self.emulator.send_signal(signal.SIGKILL)
        self.emulator.wait(timeout=10)

    def repair_hardware(self) -> None:
        """A new drive on the same port."""
        self.emulator, _ = start_emulator(self.params_file, self.env, self.tmp / "emulator2.log", self.port)
        self.procs.append(self.emulator)


class Probe:
    """The suite's ROS side: COMMAND publisher, THRUST and /diagnostics subscriber, lifecycle clients."""

    def __init__(self, impl: Implementation, domain: int) -> None:
        import rclpy

        from riser_msgs_py import command_auth
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import WrenchStamped
        from lifecycle_msgs.srv import ChangeState, GetState
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        from riser_msgs_py import contract as c
        from riser_msgs_py import convert as cv
        from riser_msgs_py.diagnostics import DIAGNOSTICS, QOS_DIAGNOSTICS, read_status

        self.impl, self.cv, self.c = impl, cv, c
        # None: the driver runs with hil.command_key "" (authentication off), the probe sends unsigned commands
        self.signer = command_auth.Signer(command_auth.load_key(impl.key_file), SOURCE) if impl.key_file else None
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = Node(SOURCE, context=self.ctx)  # the configured command source (hil.command_source)
        self.thrust: list[tuple[int, float]] = []
        self.diag: list[dict] = []
        self.sent: set[int] = set()
        self.ms = 0
        self.node.create_subscription(WrenchStamped, c.THRUST, lambda m: self.thrust.append(cv.read_wrench(m)),
                                      c.QOS_CONTROL)
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on_diag, QOS_DIAGNOSTICS)
        self._read_status = read_status
        self.pub = self.node.create_publisher(WrenchStamped, c.COMMAND, c.QOS_CONTROL)
        self.change = self.node.create_client(ChangeState, f"/{impl.node_name}/change_state")
        self.get = self.node.create_client(GetState, f"/{impl.node_name}/get_state")
        self.ChangeState, self.GetState = ChangeState, GetState
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)

    def _on_diag(self, msg) -> None:
        for st in msg.status:
            if st.name == self.impl.node_name:
                self.diag.append(self._read_status(st))

    def spin(self) -> None:
        self.ex.spin_once(timeout_sec=0.02)

    def wait(self, predicate, timeout: float = 30.0) -> bool:
        return wait_for(predicate, timeout, self.spin)

    def close(self) -> None:
        import rclpy

        self.ex.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)

    # ---- lifecycle ----
    def state(self) -> str:
        assert self.wait(lambda: self.get.service_is_ready(), 60), f"no /{self.impl.node_name}/get_state service"
        fut = self.get.call_async(self.GetState.Request())
        assert self.wait(fut.done, 30)
        return fut.result().current_state.label

    def transition(self, tid: int) -> bool:
        assert self.wait(lambda: self.change.service_is_ready(), 60), f"no /{self.impl.node_name}/change_state"
        fut = self.change.call_async(self.ChangeState.Request(transition=self._transition(tid)))
        assert self.wait(fut.done, 30), f"transition {tid}: no answer"
        return bool(fut.result().success)

    def ensure_active(self) -> None:
        """Configure and activate if a test runs on its own (the suite in file order finds it active)."""
        from lifecycle_msgs.msg import Transition

        state = self.state()
        if state == "unconfigured":
            assert self.transition(Transition.TRANSITION_CONFIGURE), "configure failed"
            state = "inactive"
        if state == "inactive":
            assert self.transition(Transition.TRANSITION_ACTIVATE), "activate failed"
        assert self.wait(self.connected, 60), "THRUST publisher or COMMAND subscription not matched"

    @staticmethod
    def _transition(tid: int):
        from lifecycle_msgs.msg import Transition

        return Transition(id=tid)

    # ---- the seam ----
    def stamp(self) -> int:
        """A new stamp [ns], later than every one sent before (k ms: below the clock stamps, ~1.8e18, until the test
        of a clock behind the commands jumps past them)."""
        self.ms += 1
        return self.ms * 1_000_000

    def connected(self) -> bool:
        return self.pub.get_subscription_count() > 0 and self.node.count_publishers(self.c.THRUST) > 0

    def disconnected(self) -> bool:
        """The driver's COMMAND subscription and THRUST publisher are gone (after cleanup): a `connected` seen
        after this is the new endpoints' match, not the old ones' (a command sent before it would be lost: the
        driver's subscription is volatile)."""
        return self.pub.get_subscription_count() == 0 and self.node.count_publishers(self.c.THRUST) == 0

    def signed(self, gamma: float, ns: int):
        """A command signed with the suite's key (contract.py: frame_id carries sender, link, freshness, tag)."""
        msg = self.cv.wrench_msg(gamma, ns)
        return self.signer.sign(msg) if self.signer is not None else msg

    def send(self, gamma: float, ns: int) -> int:
        """Publish one signed command; returns the index of the first THRUST that can answer it."""
        return self.send_msg(self.signed(gamma, ns))

    def send_msg(self, msg) -> int:
        """Publish this command message as it is (signed, forged or not signed at all)."""
        at = len(self.thrust)
        self.sent.add(self.cv.read_wrench(msg)[0])
        self.pub.publish(msg)
        return at

    def command(self, gamma: float, ns: int | None = None, timeout: float = 20.0) -> tuple[int, float]:
        """Send a command and wait for its answer (the first THRUST with its stamp after now)."""
        ns = self.stamp() if ns is None else ns
        at = self.send(gamma, ns)
        assert self.wait(lambda: any(t[0] == ns for t in self.thrust[at:]), timeout), \
            f"no THRUST answered the command stamped {ns} ns (gamma = {gamma})"
        return next(t for t in self.thrust[at:] if t[0] == ns)

    def is_watchdog(self, msg: tuple[int, float]) -> bool:
        """A THRUST that answers no command: stamped by the driver's clock."""
        return msg[0] not in self.sent

    def fresh(self) -> None:
        """Wait for the watchdog's zero: the thruster is stopped, its play starts again from zero."""
        at = len(self.thrust)
        assert self.wait(lambda: any(self.is_watchdog(t) for t in self.thrust[at:]), 20 * WATCHDOG + 20), \
            f"no watchdog zero within {20 * WATCHDOG + 20:g} s of silence"



def close_all(probe: Probe | None, impl: Implementation) -> None:
    if probe is not None:
        probe.close()
    stop(*impl.procs)
