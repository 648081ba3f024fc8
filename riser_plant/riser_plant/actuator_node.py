"""`backlash_actuator`: the simulated vessel thruster, and the template a real thruster driver follows.

A lifecycle node (hardware-facing parts are): configure creates the publisher/subscriber and the backlash
(4) with the actuator's own parameters (backlash.varrho, backlash.B: the *true* backlash, unknown to the
controller) followed by the thruster limits (thruster.tau_max, rate_max, time_constant, each 0 = off,
applied every control.period: riser_core.actuator, the same model as the headless loop); activate arms
the command watchdog. For every COMMAND it publishes one THRUST with the same
stamp (contract.py); a re-sent command (same stamp) is answered without being applied twice. If no command
arrives within hil.watchdog_timeout (wall time) while active, it commands zero thrust, publishes it stamped
with its clock (simulation time when use_sim_time is set) and warns once until commands resume.
"""
from __future__ import annotations

import time

from geometry_msgs.msg import WrenchStamped
from rclpy.lifecycle import LifecycleNode, State, TransitionCallbackReturn

from riser_core.actuator import Actuator
from riser_core.errors import ConfigError, RiserError
from riser_msgs_py import contract as c
from riser_msgs_py import convert as cv
from riser_msgs_py import diagnostics as dg
from riser_msgs_py.node_utils import load_params, refuse_runtime_changes, run_node, startup, warm_up


class BacklashActuatorNode(LifecycleNode):
    def __init__(self, node_name: str = "backlash_actuator", **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        with startup(self):
            self.params = load_params(self, "actuator parameters")
            Actuator.from_params(self.params)  # a bad backlash is a start-up error (exit 2), not a failed configure
            if not float(self.params["hil.watchdog_timeout"]) > 0:
                raise ConfigError(f"hil.watchdog_timeout must be > 0, got {self.params['hil.watchdog_timeout']}")
        refuse_runtime_changes(self)
        self.actuator: Actuator | None = None
        self.pub = None
        self.sub = None
        self.watchdog = None
        self.last_command_wall = 0.0
        self.last_stamp = -1
        self.last_tau = 0.0
        self.tripped = False
        self.commands = 0
        duration, period = float(self.params["hil.duration"]), float(self.params["control.period"])
        self.final_ns = cv.seconds_to_ns(duration) - cv.seconds_to_ns(period) if duration > 0 else None
        self.window = dg.Window()
        self.lifecycle = "unconfigured"
        self.diag = dg.Diagnostics(self, hardware_id="simulated thruster: backlash (4) + thruster limits",
                                   extra=self.diag_values)
        for key in ("commands", "resent_commands", "watchdog_trips"):
            self.diag.count(key, 0)
        self.diag.hold("lifecycle", dg.WARN, "inactive: the thruster is not driven")
        if self.params["hil.autostart"]:
            self.trigger_configure()
            self.trigger_activate()

    # ---- lifecycle ----
    def on_configure(self, state: State) -> TransitionCallbackReturn:
        try:
            self.actuator = Actuator.from_params(self.params)
            warm_up(self.actuator)
            self.timeout = float(self.params["hil.watchdog_timeout"])
        except RiserError as exc:
            self.get_logger().error(str(exc))
            return TransitionCallbackReturn.FAILURE
        self.pub = self.create_lifecycle_publisher(WrenchStamped, c.THRUST, c.QOS_CONTROL)
        self.msg = cv.wrench_msg(0.0, 0)  # reused: publish serialises it
        self.sub = self.create_subscription(WrenchStamped, c.COMMAND, self.on_command, c.QOS_CONTROL)
        self.get_logger().info(f"configured: {self.actuator.describe()}, watchdog {self.timeout:g} s")
        self.lifecycle = "inactive"
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: State) -> TransitionCallbackReturn:
        self.last_command_wall = time.monotonic()
        self.tripped = False
        self.watchdog = self.create_timer(min(0.05, self.timeout / 4), self.check_watchdog)
        self.lifecycle = "active"
        self.diag.release("lifecycle")
        return super().on_activate(state)

    def on_deactivate(self, state: State) -> TransitionCallbackReturn:
        if self.watchdog is not None:
            self.destroy_timer(self.watchdog)
            self.watchdog = None
        self.lifecycle = "inactive"
        self.diag.release("watchdog")
        self.diag.hold("lifecycle", dg.WARN, "inactive: the thruster is not driven")
        return super().on_deactivate(state)

    def on_cleanup(self, state: State) -> TransitionCallbackReturn:
        if self.sub is not None:
            self.destroy_subscription(self.sub)
        if self.pub is not None:
            self.destroy_lifecycle_publisher(self.pub)
        self.sub = self.pub = self.actuator = None
        self.lifecycle = "unconfigured"
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: State) -> TransitionCallbackReturn:
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: State) -> TransitionCallbackReturn:
        self.get_logger().error("error: commanding zero thrust")
        self.stop_thrust()
        self.lifecycle = "error processed: unconfigured"
        self.diag.raise_level(dg.ERROR, "lifecycle error: zero thrust commanded")
        return TransitionCallbackReturn.SUCCESS

    # ---- the seam ----
    @property
    def active(self) -> bool:
        return self.watchdog is not None

    def on_command(self, msg: WrenchStamped) -> None:
        if not self.active or self.actuator is None:
            return
        ns, gamma = cv.read_wrench(msg)
        self.last_command_wall = time.monotonic()
        if self.tripped:
            self.tripped = False
            self.diag.release("watchdog")
            self.get_logger().info("commands resumed")
        if ns > self.last_stamp:  # a new command: through the backlash; a re-sent (or stale) one: answered again
            self.last_tau = self.actuator.update(gamma)
            self.last_stamp = ns
            self.commands += 1
            self.diag.count("commands")
        else:
            self.diag.count("resent_commands")
        self.pub.publish(cv.set_wrench(self.msg, self.last_tau, ns))

    def stop_thrust(self) -> None:
        if self.actuator is not None:
            self.actuator.reset()  # the thruster is stopped: the play starts again from zero
        self.last_tau = 0.0
        if self.pub is not None and self.active:
            self.pub.publish(cv.wrench_msg(0.0, self.get_clock().now().nanoseconds))

    def check_watchdog(self) -> None:
        if time.monotonic() - self.last_command_wall <= self.timeout:
            return
        if not self.tripped:
            self.tripped = True
            self.get_logger().warn(f"watchdog: no command for {self.timeout:g} s, zero thrust")
            if self.commands and not self.run_complete:  # a command stream that stopped: ERROR while it lasts
                text = f"watchdog tripped: no command for {self.timeout:g} s, zero thrust"
                self.diag.count("watchdog_trips")
                self.diag.raise_level(dg.ERROR, text)  # reported even if commands resume before the next report
                self.diag.hold("watchdog", dg.ERROR, text)
        self.stop_thrust()
        self.last_command_wall = time.monotonic()  # one zero-thrust message per timeout period

    @property
    def run_complete(self) -> bool:
        """The last command answered the final sample of hil.duration: zero thrust after it is the normal end."""
        return self.final_ns is not None and self.last_stamp >= self.final_ns

    def diag_values(self) -> dict:
        """Per-report values: lifecycle state, watchdog state, command rate, the thrust applied."""
        self.window.advance()
        watchdog = ("off" if not self.active else "armed" if not self.tripped else "waiting for commands"
                    if not self.commands else "run complete: zero thrust" if self.run_complete else "tripped")
        return {"lifecycle": self.lifecycle, "watchdog": watchdog,
                "command_rate_hz": round(self.window.rate("commands", self.commands), 3), "last_tau_N": self.last_tau}


def main(args=None) -> int:
    return run_node(BacklashActuatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
