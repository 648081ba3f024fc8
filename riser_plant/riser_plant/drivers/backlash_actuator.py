# PYTHON_ARGCOMPLETE_OK
"""`backlash_actuator`: the simulated vessel thruster, and the template a real thruster driver follows.

A ThrusterDriver (riser_plant.drivers.seam: the contract's rules, the lifecycle and /diagnostics are the
framework's) with the hardware side only: configure builds the backlash (4) with the actuator's own parameters
(backlash.varrho, backlash.B: the *true* backlash, unknown to the controller) followed by the thruster limits
(thruster.tau_max, rate_max, time_constant, each 0 = off, applied every control.period: riser_core.plant.actuator,
the same model as the headless loop). Each new command is applied once and the delivered thrust returned; the
thruster faults of faults.file (riser_core.faults: stuck, loss, off) act on it at sample k = stamp / period,
as in the headless loop. stop() resets the play: a stopped thruster starts again from zero.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from riser_core.plant.actuator import Actuator
from riser_core.errors import RiserError
from riser_core.faults import THRUSTER, Faults
from riser_core.sampling import steps_in
from riser_msgs_py import convert as cv
from riser_msgs_py.node_utils import run_node
from riser_plant.drivers.seam import ThrusterDriver
from riser_plant.fault_report import FaultReporter


@dataclass(frozen=True)
class Settings:
    period_ns: int  # the control period snapped to dt [ns]: a command's sample index is its stamp / period
    faults: Faults  # the thruster faults of faults.file
    last_k: int  # the last sample of hil.duration (-1: open-ended)


class BacklashActuatorNode(ThrusterDriver):
    def __init__(self, node_name: str = "backlash_actuator", **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        self.actuator: Actuator | None = None
        self.fault_report = FaultReporter(self, self.settings.faults, (THRUSTER,), self.settings.last_k)

    def check_params(self, params: Mapping[str, Any]) -> Settings:
        Actuator.from_params(params)  # a bad backlash is a start-up error (exit 2), not a failed configure
        dt = float(params["grid.dt"])
        n_ctrl = steps_in(float(params["control.period"]), dt, "control.period")
        faults = Faults.from_params(params, n_ctrl * dt)  # the thruster side: plain Python, nothing to load
        period_ns = cv.seconds_to_ns(n_ctrl * dt)
        duration = float(params["hil.duration"])
        return Settings(period_ns, faults, round(duration * 1e9 / period_ns) - 1 if duration > 0 else -1)

    def hardware_id(self, settings: Settings) -> str:
        return "simulated thruster: backlash (4) + thruster limits"

    def configure_hardware(self) -> str | None:
        try:
            self.actuator = Actuator.from_params(self.params)
        except RiserError as exc:
            return str(exc)
        self.get_logger().info(f"configured: {self.actuator.describe()}, {self.watchdog_text}")
        return None

    def release_hardware(self) -> None:
        self.actuator = None

    def write(self, gamma: float, stamp_ns: int) -> float:
        assert self.actuator is not None  # configured: the framework only writes while active
        tau = self.actuator.update(gamma)
        if self.fault_report:  # the thruster faults: what the faulty thruster delivers
            k = stamp_ns // self.settings.period_ns
            tau = self.settings.faults.thruster(k, tau)
            self.fault_report.update(k, stamp_ns)
        return tau

    def stop(self) -> None:
        if self.actuator is not None:
            self.actuator.reset()  # the thruster is stopped: the play starts again from zero


def main(args=None) -> int:
    return run_node(BacklashActuatorNode, args, cli=True)


if __name__ == "__main__":
    raise SystemExit(main())
