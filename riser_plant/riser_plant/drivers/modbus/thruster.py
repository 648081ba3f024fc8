# PYTHON_ARGCOMPLETE_OK
"""`modbus_thruster`: the lifecycle driver node of a thruster drive on Modbus TCP (riser_plant.drivers.modbus.register_map).

The seam (COMMAND in, THRUST out: authentication, stamps, watchdog, NaN refusal, lifecycle) is
riser_plant.drivers.seam's ThrusterDriver, exactly as for `backlash_actuator`; this node adds the drive:

  * configure connects to modbus.address (unit modbus.unit_id) within modbus.connect_timeout; a drive that
    does not answer fails the transition (the node stays unconfigured, the reason in the log and on
    /diagnostics). cleanup disconnects.
  * every new command: SETPOINT = gamma, HEARTBEAT advanced, CONTROL = ENABLE, the feedback read back
    (riser_plant.drivers.modbus.link), and THRUST = the delivered thrust FEEDBACK with the command's stamp. The
    executor waits at most modbus.io_budget (and at most half of control.period) for an exchange; past it,
    the command is answered with the last feedback (counted as io_overruns) and the exchange finishes in
    the background (the newest set-point wins).
  * watchdog, deactivate and shutdown stop the thruster: SETPOINT 0, ENABLE clear (the drive resets its play).
  * the link drops: THRUST is 0 while it is down (the drive stops itself once the heartbeat stops:
    modbus.drive_timeout), the link reconnects with exponential backoff; down for longer than
    modbus.reconnect_timeout: the node deactivates with an error, so on_error commands zero thrust and
    leaves it unconfigured (configure again once the drive is back).
  * /diagnostics (hardware_id thruster@HOST:PORT): link up/down (ERROR while down), reconnects, io_overruns,
    the drive's status bits, commands, refused commands, watchdog trips.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from riser_core.errors import ConfigError
from riser_msgs_py.diagnostics import ERROR, WARN
from riser_msgs_py.node_utils import run_node
from riser_plant.drivers.modbus import register_map as mm
from riser_plant.drivers.modbus.link import LinkSettings, ModbusLink
from riser_plant.drivers.seam import ThrusterDriver


@dataclass(frozen=True)
class Settings:
    link: LinkSettings
    budget: float  # the longest a command waits for its exchange in the executor [s]


class ModbusThrusterNode(ThrusterDriver):
    def __init__(self, node_name: str = "modbus_thruster", **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        self.link: ModbusLink | None = None
        self.monitor = None
        self.heartbeat = 0
        self.seq = 0
        self.overruns = 0
        self.zero_while_down = 0
        self.link_was_up = True

    def check_params(self, params: Mapping[str, Any]) -> Settings:
        try:
            link = LinkSettings.from_params(params)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        budget = float(params["modbus.io_budget"])
        if not 0 < budget <= 1.0:
            raise ConfigError(f"modbus.io_budget must be in (0, 1] s, got {budget:g}")
        period = float(params["control.period"])
        if period > 0:  # a command waits at most half a sample: the executor must keep up with the next one
            budget = min(budget, 0.5 * period)
        return Settings(link, budget)

    def hardware_id(self, settings: Settings) -> str:
        return f"thruster@{settings.link.host}:{settings.link.port}"

    @property
    def where(self) -> str:
        return f"{self.settings.link.host}:{self.settings.link.port}"

    # ---- lifecycle ----
    def configure_hardware(self) -> str | None:
        link = ModbusLink(self.settings.link)
        error = link.open()
        if error:
            return error
        self.link, self.link_was_up = link, True
        self.monitor = self.create_timer(0.05, self.check_link)
        self.health.release("link")
        self.get_logger().info(f"configured: drive at {self.where} unit {self.settings.link.unit_id}, io budget "
                               f"{1e3 * self.settings.budget:g} ms, {self.watchdog_text}")
        return None

    def release_hardware(self) -> None:
        if self.monitor is not None:
            self.destroy_timer(self.monitor)
            self.monitor = None
        if self.link is not None:
            self.link.close()
            self.link = None

    def check_link(self) -> None:
        """The link's state on /diagnostics; a drive gone for good takes the node to on_error."""
        link = self.link
        if link is None:
            return
        if link.up != self.link_was_up:
            self.link_was_up = link.up
            if link.up:
                self.get_logger().info(f"link to {self.where} up again (reconnect {link.reconnects})")
            else:
                self.get_logger().warn(f"link to {self.where} down ({link.last_error}): zero thrust reported, "
                                       f"reconnecting with backoff")
        if link.up:
            self.health.release("link")
        else:
            self.health.hold("link", ERROR, f"link to {self.where} down: reconnecting ({link.last_error})")
        if link.gave_up:
            timeout = self.settings.link.reconnect_timeout
            self.get_logger().error(f"the drive at {self.where} has not answered for {timeout:g} s: giving up")
            self.health.hold("link", ERROR, f"drive lost for {timeout:g} s: unconfigured")
            self.hardware_lost(f"drive at {self.where} lost for {timeout:g} s")

    # ---- the drive ----
    def send(self, setpoint: float, control: int) -> float:
        """One exchange with the drive: the delivered thrust [N] (0 while the link is down)."""
        link = self.link
        if link is None or not link.up:
            self.zero_while_down += 1
            return 0.0
        self.heartbeat = (self.heartbeat + 1) & 0xFFFF
        self.seq += 1
        budget = self.settings.budget
        fb = link.exchange(self.seq, setpoint, self.heartbeat, control, budget)
        if fb is None:
            if not link.up:
                self.zero_while_down += 1
                return 0.0
            self.overruns += 1
            self.health.count("io_overruns")
            self.health.raise_level(WARN, f"drive exchange over the {1e3 * budget:g} ms budget")
            return link.last.tau if link.last is not None else 0.0
        if not fb.acked:
            self.health.raise_level(WARN, "the drive did not acknowledge the heartbeat in time")
        return fb.tau

    def write(self, gamma: float, stamp_ns: int) -> float:
        return self.send(gamma, mm.CONTROL_ENABLE)

    def stop(self) -> None:
        self.send(0.0, 0)

    def hardware_values(self) -> dict:
        """The link's values on /diagnostics (the framework adds lifecycle, watchdog, command rate, thrust)."""
        link = self.link
        values: dict[str, object] = {"link": "up" if link is not None and link.up else "down",
                                     "zero_while_down": self.zero_while_down}
        if link is not None:
            values["reconnects"] = link.reconnects
            values["link_failures"] = link.failures
            if link.last is not None:
                values["drive_status"] = mm.status_text(link.last.status)
                values["feedback_N"] = link.last.tau
                values["exchange_latency_s"] = link.last.latency
        return values


def main(args=None) -> int:
    import sys

    # the link's worker thread runs pymodbus (Python) back to back at high rates: hand the GIL over within
    # 0.5 ms instead of the default 5 ms, so that a command never waits a whole interval for the executor
    sys.setswitchinterval(5e-4)
    return run_node(ModbusThrusterNode, args, cli=True)


if __name__ == "__main__":
    raise SystemExit(main())
