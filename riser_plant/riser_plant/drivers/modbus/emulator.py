# PYTHON_ARGCOMPLETE_OK
"""`riser-thruster-emulator`: a thruster drive on Modbus TCP (a plain process, not a ROS node).

    riser-thruster-emulator --host 127.0.0.1 --port PORT [--params FILE ...] [--set key=value ...]

Serves the register map of riser_plant.drivers.modbus.register_map with pymodbus's server. The drive dynamics are the core's
thruster model (riser_core.plant.actuator.Actuator: the true backlash (4) backlash.varrho / backlash.B, then
thruster.tau_max, rate_max, time_constant) advanced every modbus.drive_tick seconds of wall time with the
set-point held (ticks are counted from the start, so a late wake-up catches up instead of slowing the drive
down). The ticks are computed when they are observed: every Modbus access first runs the ticks due by then, each
at its own instant of the tick grid (a write takes effect from the next tick on, a read sees every tick before
it), and a background task does the same every CATCH_UP_S so that a long silence is not caught up in one burst.
That is the same drive as one woken every tick, without a thousand wake-ups a second. The drive stops the
thruster when the heartbeat has not advanced for modbus.drive_timeout seconds.
Port 0 picks a free port; the line "listening on HOST:PORT" on stdout says which, once the drive answers.
SIGINT/SIGTERM stop it cleanly.
"""
from __future__ import annotations

import argparse
import asyncio
import logging
import math
import signal
import sys
import time
from collections.abc import Mapping, Sequence
from typing import cast

from riser_core.plant.actuator import Actuator
from riser_core.errors import ConfigError, RiserError
from riser_plant.drivers.modbus import register_map as mm

EXIT_BAD_INPUT = 2
CATCH_UP_S = 0.05  # the background task runs the due ticks at least this often [s of wall time]


class Drive:
    """The drive's state: the registers' meaning, advanced by `tick` (one drive tick of wall time)."""

    def __init__(self, params: Mapping, now: float) -> None:
        self.tick_s = float(params["modbus.drive_tick"])
        self.timeout = float(params["modbus.drive_timeout"])
        if not 0 < self.tick_s <= 0.1:
            raise ConfigError(f"modbus.drive_tick must be in (0, 0.1] s, got {self.tick_s:g}")
        if not self.tick_s < self.timeout <= 60:
            raise ConfigError(f"modbus.drive_timeout must be > modbus.drive_tick and <= 60 s, got {self.timeout:g}")
        self.actuator = Actuator(float(params["backlash.varrho"]), float(params["backlash.B"]),
                                 float(params["thruster.tau_max"]), float(params["thruster.rate_max"]),
                                 float(params["thruster.time_constant"]), self.tick_s)
        self.setpoint = 0.0
        self.heartbeat = 0
        self.control = 0
        self.heartbeat_wall = -math.inf  # when the heartbeat last advanced (never yet: stopped)
        self.ack = 0
        self.timeouts = 0
        self.lost = False
        self.tau = 0.0
        self.status = mm.STATUS_READY
        self.ticks = 0
        self.started = now

    def advance(self, now: float) -> None:
        """Run every tick due by `now` (wall), each at its own instant started + (i + 1) tick_s."""
        due = int((now - self.started) / self.tick_s)
        while self.ticks < due:
            self.tick(self.started + (self.ticks + 1) * self.tick_s)

    def write(self, address: int, values: Sequence[int], now: float) -> None:
        """A write of the driver's registers (any sub-range of 0-3)."""
        regs = {address + i: int(v) for i, v in enumerate(values)}
        if mm.SETPOINT in regs or mm.SETPOINT + 1 in regs:
            words = [regs.get(mm.SETPOINT, mm.float_to_regs(self.setpoint)[0]),
                     regs.get(mm.SETPOINT + 1, mm.float_to_regs(self.setpoint)[1])]
            value = mm.regs_to_float(words)
            self.setpoint = value if math.isfinite(value) else 0.0  # a drive never follows a NaN
        if mm.HEARTBEAT in regs and regs[mm.HEARTBEAT] != self.heartbeat:
            self.heartbeat = regs[mm.HEARTBEAT]
            self.heartbeat_wall = now
        if mm.CONTROL in regs:
            self.control = regs[mm.CONTROL]

    def tick(self, now: float) -> None:
        """One drive tick: the thruster model with the set-point held, or stopped."""
        alive = now - self.heartbeat_wall <= self.timeout
        if not alive and not self.lost and self.heartbeat_wall > -math.inf:
            self.timeouts += 1
        self.lost = not alive
        status = mm.STATUS_READY | (mm.STATUS_HEARTBEAT_LOST if self.lost else 0)
        if alive and self.control & mm.CONTROL_ENABLE:
            before = self.tau
            self.tau = self.actuator.update(self.setpoint)
            status |= mm.STATUS_RUNNING
            p = self.actuator.params
            if p[2] > 0 and abs(self.tau) >= p[2]:
                status |= mm.STATUS_AT_TAU_LIMIT
            if p[3] > 0 and abs(self.tau - before) >= p[3] * self.tick_s * (1 - 1e-9):
                status |= mm.STATUS_AT_RATE_LIMIT
        else:
            self.actuator.reset()
            self.tau = 0.0
        self.status = status
        self.ack = self.heartbeat  # this tick has taken in the set-point of this heartbeat
        self.ticks += 1

    def feedback(self) -> list[int]:
        """Registers 10-16."""
        return [*mm.float_to_regs(self.tau), self.status, self.ack, self.timeouts & 0xFFFF,
                min(int(round(self.timeout * 1000)), 0xFFFF), min(int(round(self.tick_s * 1e6)), 0xFFFF)]


class Emulator:
    """The pymodbus server and the tick loop around one `Drive`."""

    def __init__(self, params: Mapping, host: str, port: int) -> None:
        self.drive = Drive(params, time.monotonic())
        self.host, self.port = host, port
        self.unit_id = int(params["modbus.unit_id"])
        if not 0 <= self.unit_id <= 247:
            raise ConfigError(f"modbus.unit_id must be in 0-247 (0: any), got {self.unit_id}")

    async def action(self, function_code: int, start_address: int, address: int, count: int,
                     registers: list[int], set_values) -> None:
        """pymodbus calls this on every access: the ticks due by now first, then a write goes to the drive, a read
        gets fresh feedback."""
        now = time.monotonic()
        self.drive.advance(now)
        if set_values is not None:
            self.drive.write(address, list(set_values), now)
        elif address + count > mm.FEEDBACK:
            off = mm.FEEDBACK - start_address
            registers[off:off + mm.READ_BLOCK[1]] = self.drive.feedback()
        return None

    def device(self):
        from pymodbus.simulator import DataType, SimData, SimDevice

        return SimDevice(id=self.unit_id, action=self.action, simdata=[
            SimData(mm.WRITE_BLOCK[0], count=mm.WRITE_BLOCK[1], values=0, datatype=DataType.REGISTERS),
            SimData(mm.READ_BLOCK[0], count=mm.READ_BLOCK[1], values=0, datatype=DataType.REGISTERS, readonly=True)])

    async def ticks(self, stop: asyncio.Event) -> None:
        """The due ticks every CATCH_UP_S while nobody accesses the drive (action runs them on each access)."""
        while not stop.is_set():
            self.drive.advance(time.monotonic())
            await asyncio.sleep(CATCH_UP_S)

    async def serve(self) -> int:
        from pymodbus.server import ModbusTcpServer

        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop.set)
        server = ModbusTcpServer(self.device(), address=(self.host, self.port))
        try:
            await server.serve_forever(background=True)
        except (RuntimeError, OSError) as exc:
            print(f"riser-thruster-emulator: error: cannot listen on {self.host}:{self.port}: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        listener = cast(asyncio.Server, server.transport)  # pymodbus's listener is an asyncio Server
        port = listener.sockets[0].getsockname()[1]
        d = self.drive
        print(f"listening on {self.host}:{port} (unit {self.unit_id}; {d.actuator.describe()}; tick "
              f"{1e3 * d.tick_s:g} ms, heartbeat timeout {d.timeout:g} s)", flush=True)
        ticker = asyncio.create_task(self.ticks(stop))
        await stop.wait()
        ticker.cancel()
        await server.shutdown()
        return 0


def build_parser() -> argparse.ArgumentParser:
    from riser_core.cli.common import ErrorParser, add_params_arg, add_set_arg, examples

    p = ErrorParser(prog="riser-thruster-emulator",
                    description="A thruster drive on Modbus TCP with the core's thruster model (riser_plant.drivers.modbus.register_map).",
                    epilog=examples("riser-thruster-emulator", "riser-thruster-emulator --port 0 --params thruster.yaml",
                                    "riser-thruster-emulator --host 0.0.0.0 --set thruster.tau_max=1e6 modbus.unit_id=3"))
    p.add_argument("--host", default="127.0.0.1", help="address to listen on")
    p.add_argument("--port", type=int, default=1502, help="TCP port (0: pick a free one and print it)")
    add_params_arg(p, "parameter files on top of paper.yaml (backlash.*, thruster.*, modbus.*)")
    add_set_arg(p, dest="sets")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    from riser_core.params import load_params

    args = build_parser().parse_args(argv)
    try:
        if not 0 <= args.port < 65536:
            raise ConfigError(f"--port must be in 0-65535 (0: a free port), got {args.port}")
        emulator = Emulator(load_params(args.params, args.sets), args.host, args.port)
    except RiserError as exc:
        print(f"riser-thruster-emulator: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    logging.getLogger("pymodbus").setLevel(logging.ERROR)  # its deprecation notes are not the user's concern
    return asyncio.run(emulator.serve())


if __name__ == "__main__":
    sys.exit(main())
