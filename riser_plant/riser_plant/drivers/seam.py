"""The actuator seam, once for every thruster driver: COMMAND in, THRUST out (riser_msgs_py.contract).

`ThrusterDriver` is the lifecycle node a driver derives from. It owns the rules of the contract (command
authentication and freshness, one THRUST per COMMAND with its stamp, re-sent and older stamps answered
without being applied, NaN/inf refused, the watchdog, the lifecycle, /diagnostics); the driver owns the
hardware. The line between them is drawn as ros2_control's ActuatorInterface draws it: a handful of hooks the
driver implements, a handful of tools it may call, and the framework's state private (names with '_').
"""
from __future__ import annotations

import math
import time
import types
from collections.abc import Mapping
from typing import Any

from geometry_msgs.msg import WrenchStamped
from rclpy.lifecycle import LifecycleNode, State, TransitionCallbackReturn

from riser_core.errors import ConfigError
from riser_msgs_py import command_auth as auth
from riser_msgs_py import contract as c
from riser_msgs_py import convert as cv
from riser_msgs_py import wire
from riser_msgs_py.diagnostics import ERROR, WARN, Diagnostics, Window
from riser_msgs_py.node_utils import load_params, refuse_runtime_changes, startup
from riser_plant.drivers.intruders import IntruderDetector


class _StartsAfterConstruction(type):
    """Runs the framework's start (hil.autostart: configure, activate) after the *whole* constructor, the
    driver's lines after super().__init__ included: a driver's fields are set before any hook runs."""

    def __call__(cls, *args, **kwargs):
        node = super().__call__(*args, **kwargs)
        node._autostart()
        return node


class ThrusterDriver(LifecycleNode, metaclass=_StartsAfterConstruction):
    """A thruster driver on the contract's seam. What a driver may touch:

    Hooks it implements (the only methods it overrides; each is called by the framework, never by the driver):
        check_params(params) -> settings   at start: validate the driver's own parameters and return what it
                                           needs (any object; it becomes self.settings). Raise ConfigError:
                                           one line, exit 2. Default: None.
        hardware_id(settings) -> str       the /diagnostics hardware_id. Default: "".
        configure_hardware() -> str|None   configure: connect to / build the hardware; an error text fails the
                                           transition (the node stays unconfigured). Default: nothing to do.
        release_hardware()                 cleanup, shutdown, error: disconnect / drop it.
        write(gamma, stamp_ns) -> float    apply one new command gamma [N] for the sample of stamp_ns [ns] and
                                           return the thrust delivered [N]. The only hook that must exist.
        stop()                             command zero thrust now (watchdog, deactivate, shutdown, error).
        hardware_values() -> dict          extra values for each /diagnostics report. Default: none.

    Tools it may use: self.params (the run's parameters, read-only), self.settings (what check_params
    returned), self.health (its /diagnostics: count, set, raise_level, hold, release), self.active,
    self.watchdog_timeout, self.hardware_lost(text) (the hardware is gone for good: deactivate through
    on_error, zero thrust), and the plain Node API for its own logging, clocks and timers (get_logger,
    get_clock, create_timer, destroy_timer).

    Not for a driver: the lifecycle callbacks (on_configure ... on_error), the command callback, the THRUST
    publisher, anything named with a leading '_'. A driver's own fields may be set after super().__init__():
    no hook runs before the whole constructor has returned.

    Lifecycle: unconfigured -configure-> inactive -activate-> active (commands applied) -deactivate-> inactive
    -cleanup-> unconfigured; shutdown from any state; a failed hook or hardware_lost goes through on_error to
    unconfigured. With hil.autostart the node configures and activates itself once constructed.
    """

    # ---- the hooks (a driver overrides these) ----
    def check_params(self, params: Mapping[str, Any]) -> Any:
        return None

    def hardware_id(self, settings: Any) -> str:
        return ""

    def configure_hardware(self) -> str | None:
        return None

    def release_hardware(self) -> None:
        pass

    def write(self, gamma: float, stamp_ns: int) -> float:
        raise NotImplementedError(f"{type(self).__name__} must implement write(gamma, stamp_ns) -> thrust")

    def stop(self) -> None:
        pass

    def hardware_values(self) -> dict:
        return {}

    # ---- the tools (a driver may call or read these) ----
    @property
    def params(self) -> Mapping[str, Any]:
        return self._params

    @property
    def settings(self) -> Any:
        return self._settings

    @property
    def health(self) -> Diagnostics:
        return self._diag

    @property
    def active(self) -> bool:
        return self._watchdog is not None

    @property
    def watchdog_timeout(self) -> float:
        return self._timeout

    @property
    def watchdog_text(self) -> str:
        """For logs: 'watchdog 0.5 s', or 'watchdog off (lockstep)'."""
        return f"watchdog {self._timeout:g} s" if self._watchdog_acts else "watchdog off (lockstep)"

    @property
    def thrust_in_force(self) -> float:
        """The thrust delivered by the last command applied [N] (0 after a stop)."""
        return self._tau

    @property
    def commands_applied(self) -> int:
        return self._commands

    def hardware_lost(self, text: str) -> None:
        """The hardware is gone for good: ERROR on /diagnostics, then deactivate (or cleanup) ends in on_error
        (zero thrust, unconfigured; configure again once it is back)."""
        self._lost = True
        self._diag.hold("hardware", ERROR, text)
        if self.active:
            self.trigger_deactivate()
        else:
            self.trigger_cleanup()

    # ---- the framework ----
    def __init__(self, node_name: str, **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        with startup(self):
            params = load_params(self, "actuator parameters")
            self._timeout = float(params["hil.watchdog_timeout"])
            # lockstep (simulation only): simulated time stands still while the plant waits for a thrust, so a
            # wall-clock timeout has nothing to protect. Its timer runs on /clock (use_sim_time) and fired when
            # the clock moved on, with the wall-time test behind it: on a loaded machine, the final /clock of a
            # run more than the timeout after its last command put a zero thrust after the run into the bag
            self._watchdog_acts = str(params["hil.mode"]) == "realtime"
            if not self._timeout > 0:
                raise ConfigError(f"hil.watchdog_timeout must be > 0, got {params['hil.watchdog_timeout']}")
            self._params = types.MappingProxyType(params)
            self._settings = self.check_params(self._params)
            command_key = auth.key_from_param(str(params["hil.command_key"]))  # unusable: one line, exit 2
        refuse_runtime_changes(self)
        duration, period = float(params["hil.duration"]), float(params["control.period"])
        self._final_ns = cv.seconds_to_ns(duration) - cv.seconds_to_ns(period) if duration > 0 else None
        self._window = Window()
        self._lifecycle = "unconfigured"
        self._diag = Diagnostics(self, self.hardware_id(self._settings), extra=self._diag_values)
        for key in ("commands", "commands_repeated", "commands_refused", "commands_unauthenticated", "watchdog_trips"):
            self._diag.count(key, 0)
        self._diag.hold("lifecycle", WARN, "inactive: the thruster is not driven")
        # only a command whose tag verifies with the run's key moves the thruster (riser_msgs_py.command_auth)
        self._auth = auth.Verifier(command_key) if command_key is not None else None
        self._diag.set("authentication", "off" if self._auth is None else "on")
        if self._auth is None:
            self._diag.hold("authentication", WARN, "command authentication off (hil.command_key \"\"): any "
                                                     "publisher on /riser/command moves the thruster")
        self._auth_refused: dict[str, int] = {}
        # the graph check only reports other publishers (riser_plant.drivers.intruders)
        self._intruders = IntruderDetector(self, str(params["hil.command_source"]), self._diag)
        self._pub = None
        self._sub = None
        self._watchdog = None
        self._msg = cv.wrench_msg(0.0, 0)  # reused: publish serialises it
        self._last_command_wall = 0.0
        self._last_stamp = -1  # the newest stamp applied [ns]
        self._tau = 0.0  # the thrust in force [N]: the answer to re-sent, stale and refused commands
        self._tripped = False
        self._lost = False
        self._commands = 0
        self._refused = 0
        self._last_refusal_log = -math.inf
        self._last_auth_log: dict[tuple[str, str], float] = {}  # (claimed sender, verdict) -> last logged

    def _autostart(self) -> None:
        if self._params["hil.autostart"]:
            self.trigger_configure()
            if self._lifecycle == "inactive":
                self.trigger_activate()

    def on_configure(self, state: State) -> TransitionCallbackReturn:
        error = self.configure_hardware()
        if error:
            self.get_logger().error(f"configure failed: {error}")
            self._diag.raise_level(ERROR, f"configure failed: {error}")
            return TransitionCallbackReturn.FAILURE
        self._lost = False
        self._diag.release("hardware")
        # THRUST and COMMAND through riser_msgs_py.wire's struct codecs (checked against rclpy's at start)
        self._pub = wire.fast_publisher(self.create_lifecycle_publisher(WrenchStamped, c.THRUST, c.QOS_CONTROL))
        self._sub = wire.subscribe(self, WrenchStamped, c.COMMAND, self._on_command, c.QOS_COMMAND_IN)
        self._lifecycle = "inactive"
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: State) -> TransitionCallbackReturn:
        if self._auth is not None:
            self._auth.activate()  # nothing signed before this moment is applied (no history after a restart)
        self._last_command_wall = time.monotonic()
        self._tripped = False
        self._watchdog = self.create_timer(min(0.05, self._timeout / 4), self._check_watchdog)
        self._lifecycle = "active"
        self._diag.release("lifecycle")
        return super().on_activate(state)

    def on_deactivate(self, state: State) -> TransitionCallbackReturn:
        if self._lost:  # the hardware is gone: on_error stops what it can
            return TransitionCallbackReturn.ERROR
        self._drop_watchdog()
        self.stop()  # an inactive driver does not leave the thruster running
        self._tau = 0.0
        self._lifecycle = "inactive"
        self._diag.release("watchdog")
        self._diag.hold("lifecycle", WARN, "inactive: the thruster is not driven")
        return super().on_deactivate(state)

    def on_cleanup(self, state: State) -> TransitionCallbackReturn:
        if self._lost:
            return TransitionCallbackReturn.ERROR
        self._release()
        self._lifecycle = "unconfigured"
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: State) -> TransitionCallbackReturn:
        self._drop_watchdog()
        self.stop()
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: State) -> TransitionCallbackReturn:
        self.get_logger().error("error: commanding zero thrust")
        self._diag.raise_level(ERROR, "lifecycle error: zero thrust")
        self._diag.count("errors")
        self._stop_thrust()
        self._drop_watchdog()
        self._release()
        self._lifecycle = "error processed: unconfigured"
        self._diag.hold("lifecycle", WARN, "inactive: the thruster is not driven")
        return TransitionCallbackReturn.SUCCESS  # back to unconfigured: configure again once the cause is fixed

    def _drop_watchdog(self) -> None:
        if self._watchdog is not None:
            self.destroy_timer(self._watchdog)
            self._watchdog = None

    def _release(self) -> None:
        if self._sub is not None:
            self.destroy_subscription(self._sub)
        if self._pub is not None:
            self.destroy_lifecycle_publisher(self._pub)
        self._sub = self._pub = None
        self.release_hardware()

    def _authentic(self, msg) -> bool:
        """The check every command passes first: its tag and freshness (riser_msgs_py.command_auth). A command
        refused here is not applied, not answered (its stamp never reaches /riser/thrust) and does not feed
        the watchdog."""
        self._intruders.on_command()
        if self._auth is None:
            return True
        verdict = self._auth.check(msg)
        if verdict == auth.OK:
            return True
        count = self._auth_refused[verdict] = self._auth_refused.get(verdict, 0) + 1
        self._diag.count("commands_unauthenticated")
        self._diag.set(f"unauthenticated.{verdict}", count)
        who = auth.sender(msg.header.frame_id)
        self._diag.raise_level(ERROR, f"refused commands that fail authentication ({verdict}, from '{who}')")
        now = time.monotonic()
        if now - self._last_auth_log.get((who, verdict), -math.inf) >= 1.0:  # a line a second per claim at most
            self._last_auth_log[(who, verdict)] = now
            self.get_logger().error(f"refused a command claiming '{who}': {verdict} ({count} so far); only "
                                    "commands signed with the run's key (hil.command_key) move the thruster")
        return False

    def _on_command(self, msg) -> None:
        """A command: a WrenchStamped or its view (riser_msgs_py.wire), read the same way."""
        if not self.active or self._pub is None or not self._authentic(msg):
            return
        ns, gamma = cv.read_wrench(msg)
        if not math.isfinite(gamma):  # refused: not applied, stamp not consumed, no watchdog feed
            self._refuse(ns, gamma)
            self._pub.publish(cv.set_wrench(self._msg, self._tau, ns))
            return
        self._last_command_wall = time.monotonic()
        if self._tripped:
            self._tripped = False
            self._diag.release("watchdog")
            self.get_logger().info("commands resumed")
        if ns > self._last_stamp:  # a new command: applied once; a re-sent (or stale) one: answered again
            self._tau = self.write(gamma, ns)
            self._last_stamp = ns
            self._commands += 1
            self._diag.count("commands")
        else:
            self._diag.count("commands_repeated")
        self._pub.publish(cv.set_wrench(self._msg, self._tau, ns))

    def _refuse(self, ns: int, gamma: float) -> None:
        self._refused += 1
        self._diag.count("commands_refused")
        self._diag.raise_level(WARN, f"refused a non-finite command ({gamma})")
        now = time.monotonic()
        if now - self._last_refusal_log >= 1.0:  # one line per second at most, the count is on /diagnostics
            self._last_refusal_log = now
            self.get_logger().warn(f"refused command {gamma} at stamp {ns} ns: thrust must be finite "
                                   f"({self._refused} refused so far); answering the thrust in force")

    def _stop_thrust(self) -> None:
        """Zero thrust now, and a zero THRUST stamped with this node's clock, and never at or before the newest
        command applied: this node's /clock may lag the plant's on a loaded machine, and a plant that orders
        thrust reports by stamp would take a zero stamped before the last command for an old report and keep
        applying the last thrust."""
        self.stop()
        self._tau = 0.0
        if self._pub is not None and self.active:
            self._pub.publish(cv.wrench_msg(0.0, max(self.get_clock().now().nanoseconds, self._last_stamp + 1)))

    def _check_watchdog(self) -> None:
        if not self._watchdog_acts or time.monotonic() - self._last_command_wall <= self._timeout:
            return
        if not self._tripped:
            self._tripped = True
            self.get_logger().warn(f"watchdog: no command for {self._timeout:g} s, zero thrust")
            if self._commands and not self._run_complete:  # a command stream that stopped: ERROR while it lasts
                text = f"watchdog tripped: no command for {self._timeout:g} s, zero thrust"
                self._diag.count("watchdog_trips")
                self._diag.raise_level(ERROR, text)  # reported even if commands resume before the next report
                self._diag.hold("watchdog", ERROR, text)
        self._stop_thrust()
        self._last_command_wall = time.monotonic()  # one zero-thrust message per timeout period

    @property
    def _run_complete(self) -> bool:
        """The last command answered the final sample of hil.duration: zero thrust after it is the normal end."""
        return self._final_ns is not None and self._last_stamp >= self._final_ns

    def _diag_values(self) -> dict:
        """Per-report values: lifecycle state, watchdog state, command rate, the thrust in force, the driver's."""
        self._window.advance()
        watchdog = ("off" if not self.active else "off (lockstep)" if not self._watchdog_acts else
                    "armed" if not self._tripped else "waiting for commands"
                    if not self._commands else "run complete: zero thrust" if self._run_complete else "tripped")
        return {"lifecycle": self._lifecycle, "watchdog": watchdog,
                "command_rate_hz": round(self._window.rate("commands", self._commands), 3), "last_tau_N": self._tau,
                **self.hardware_values()}
