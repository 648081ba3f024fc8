"""What every command line of the project shares: the one-line usage errors and exit statuses, the conventions
(--version, defaults and examples in every --help, shell completion, --params A B, one progress line with rate
and ETA), the scenario options (riser-sim run/compare, riser-hil) and how they resolve into parameters. Used by
riser-sim, riser-hil, riser-bag, riser-live and the thruster emulator.

Shell completion (argcomplete): every console script carries the PYTHON_ARGCOMPLETE_OK marker; enable it per
tool with `eval "$(register-python-argcomplete riser-sim)"` (likewise riser-hil, riser-bag, ...), or for every
marked tool at once with `activate-global-python-argcomplete`.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from collections.abc import Sequence
from typing import Any, NoReturn, Optional, TextIO

from ..params import Params, load_params, merge
from ..tables import registry
from ..tables.descriptors import BY_NAME

EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """--help with every option's default (argparse's ArgumentDefaultsHelpFormatter, without the noise of
    `default: None` / `False` / `[]`, nor a second default where the help text names one) and the
    description and examples (epilog) as written."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        empty = default is None or default is False or (isinstance(default, (list, tuple, str)) and not default)
        if ("%(default)" in text or "default" in text.lower() or empty or default is argparse.SUPPRESS
                or not action.option_strings or isinstance(action, argparse._VersionAction)):
            return text
        return f"{text} (default: %(default)s)"


def version_text(prog: str) -> str:
    """`PROG VERSION` of the installed riser-core distribution (every tool of the project shares it)."""
    from importlib import metadata

    try:
        version = metadata.version("riser-core")
    except metadata.PackageNotFoundError:  # pragma: no cover - run from a source tree without installing
        version = "unknown"
    return f"{prog} {version}"


def examples(*lines: str) -> str:
    """An epilog of example command lines."""
    return "examples:\n" + "\n".join(f"  {line}" for line in lines)


class ErrorParser(argparse.ArgumentParser):
    """argparse whose usage errors are one line on stderr and exit status 2; its --help shows defaults and the
    epilog as written (HelpFormatter). A top-level parser (no `parent_prog`) has --version."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        top = kwargs.pop("top", "prog" in kwargs and " " not in str(kwargs["prog"]))
        super().__init__(*args, **kwargs)
        if top:
            self.add_argument("--version", action="version", version=version_text(self.prog))

    def error(self, message: str) -> NoReturn:  # one line, exit 2
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")

    def parse_args(self, args: Any = None, namespace: Any = None) -> Any:
        complete(self)
        return super().parse_args(args, namespace)


def complete(parser: argparse.ArgumentParser) -> None:
    """Shell completion: answer the shell's completion request (argcomplete, only when the shell asks: the
    _ARGCOMPLETE environment variable), else nothing."""
    import os

    if "_ARGCOMPLETE" not in os.environ:
        return
    try:
        import argcomplete
    except ImportError:  # pragma: no cover - argcomplete is in the lock
        return
    argcomplete.autocomplete(parser)


def add_params_arg(p: argparse.ArgumentParser, what: str = "parameter file(s), applied in order on top of the "
                   "defaults") -> None:
    """--params: several files as `--params A B` or `--params A --params B` (both, every tool)."""
    p.add_argument("--params", action="extend", nargs="+", default=[], metavar="FILE.yaml", help=what)


def add_set_arg(p: argparse.ArgumentParser, dest: str = "set") -> None:
    """--set key=value: several as `--set a=1 b=2` or repeated."""
    p.add_argument("--set", action="extend", nargs="+", default=[], metavar="key=value", dest=dest,
                   help="override parameters, e.g. riser.EI=2e7 (after the files)")


def add_quiet_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quiet", "-q", action="store_true", help="no progress line on stderr")


class Progress:
    """The one progress line of every long job (runs, sweeps, bag export): done / total, percentage, rate and
    ETA on stderr, redrawn in place. Silent when the stream is not a terminal or with `quiet`, except that
    `every` > 0 prints a plain line at most every `every` seconds there (riser-hil: its stderr is the run's
    log, followed by tools). Nothing is shown before `after` seconds (short jobs stay silent)."""

    def __init__(self, total: float, label: str, unit: str = "", rate: str = "per s", quiet: bool = False,
                 stream: Optional[TextIO] = None, after: float = 2.0, every: float = 0.0,
                 rate_scale: float = 1.0) -> None:
        self.total, self.label, self.unit, self.rate_name, self.rate_scale = float(total), label, unit, rate, rate_scale
        self.stream = stream if stream is not None else sys.stderr
        tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.redraw = tty and not quiet
        self.every = 0.0 if quiet else (every if not tty else 0.0)
        self.after = after
        self.t0 = time.monotonic()
        self.last = -math.inf
        self.shown = False
        self.done = 0.0

    def text(self, done: float, now: Optional[float] = None) -> str:
        """`label done / total unit (pct %), rate, ETA` for `done` at time `now`."""
        wall = max((time.monotonic() if now is None else now) - self.t0, 1e-9)
        rate = done / wall
        pct = 100.0 * done / self.total if self.total > 0 else 100.0
        eta = (self.total - done) / rate if rate > 0 and self.total > 0 else math.inf
        unit = f" {self.unit}" if self.unit else ""
        speed = f"{rate * self.rate_scale:.3g} {self.rate_name}"
        if self.total <= 0:  # open-ended (riser-hil --duration 0): no percentage, no ETA
            return f"  {self.label} {done:8.2f}{unit}, {speed}"
        return f"  {self.label} {done:8.2f} / {self.total:.2f}{unit} ({pct:5.1f} %), {speed}, ETA {format_duration(eta)}"

    def step(self, n: float = 1.0) -> None:
        """`n` more units done."""
        self.update(self.done + n)

    def update(self, done: float) -> None:
        """`done` units done so far: redraw (a terminal, at most 10 times a second) or a line every `every` s."""
        self.done = done
        now = time.monotonic()
        if now - self.t0 < self.after and done < self.total:
            return
        if self.redraw and now - self.last >= 0.1:
            self.stream.write("\r\033[K" + self.text(done, now))
            self.stream.flush()
            self.last, self.shown = now, True
        elif self.every > 0 and now - self.last >= self.every:
            self.stream.write(self.text(done, now) + "\n")
            self.stream.flush()
            self.last = now

    def note(self, line: str) -> None:
        """A line that must stay (an error row of a sweep): printed above the progress line."""
        if self.redraw and self.shown:
            self.stream.write("\r\033[K")
        self.stream.write(line + "\n")
        self.stream.flush()

    def close(self, done: Optional[float] = None) -> None:
        """End the line (the final count when given)."""
        if done is not None and self.shown:
            self.stream.write("\r\033[K" + self.text(done))
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()


def format_duration(seconds: float) -> str:
    """3 s, 4 min 05 s, 1 h 02 min; '?' when unknown."""
    if not math.isfinite(seconds):
        return "?"
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


def refuse_existing(out: Path, force: bool, flag: str = "--out") -> None:
    """An output folder that exists and is not empty is refused unless `force` (as a bag is never overwritten):
    nothing already recorded is lost by a repeated command line."""
    from ..errors import ConfigError

    if out.is_dir() and any(out.iterdir()) and not force:
        raise ConfigError(f"{flag} {out}: exists and is not empty; give a new folder, or --force to write over it")


def add_force_arg(p: argparse.ArgumentParser, what: str = "write into an existing, non-empty --out folder "
                  "(its files are replaced)") -> None:
    p.add_argument("--force", action="store_true", help=what)


# riser-hil with neither --controller nor --control-period: the HIL scenario (adaptive_inverse_hil at 10 ms)
HIL_DEFAULT_PARAMS = ("thruster.yaml",)


def _param_default(key: str) -> str:
    """` (default: KEY = VALUE of paper.yaml)` for the help of a flag that sets parameter KEY."""
    from ..params import default_params

    return f" (default: {key} = {default_params()[key]!r})"


def add_scenario_args(p: argparse.ArgumentParser, with_controller: bool, hil: bool = False) -> None:
    if with_controller:
        default = (f" (default with neither this nor --control-period: {' '.join(HIL_DEFAULT_PARAMS)}, i.e. "
                   "adaptive_inverse_hil at 0.01 s with the thruster limits)") if hil else ""
        p.add_argument("--controller", help=registry.names_help() + (default or _param_default("control.controller")))
        p.add_argument("--control-period", type=float, help="control sample period [s] (0 = every FD step)"
                       + (default or _param_default("control.period")))
    p.add_argument("--duration", type=float, required=True, help="simulated time [s]")
    p.add_argument("--segments", type=int, help="number of FD segments N" + _param_default("grid.segments"))
    p.add_argument("--dt", type=float, help="FD time step [s]" + _param_default("grid.dt"))
    p.add_argument("--integrator", choices=BY_NAME["grid.integrator"].choices, help="grid.integrator: fd (central differences every dt, "
                   "the reference) or exact (one transition per control period; needs a period > 0)"
                   + _param_default("grid.integrator"))
    add_params_arg(p)
    add_set_arg(p)
    p.add_argument("--faults", metavar="FILE.yaml",
                   help="inject the sensor and thruster faults of this file (docs/inject_faults.md; = faults.file)")
    p.add_argument("--output-period", type=float, help="trace/field sample period [s]" + _param_default("output.period"))
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    add_force_arg(p)
    add_quiet_arg(p)


def resolve_params(args: argparse.Namespace, default_files: Sequence[str] = ()) -> Params:
    """Defaults <- `default_files` (only when neither --controller nor --control-period is given) <- --params
    files <- --set <- the dedicated flags."""
    files = list(args.params)
    if getattr(args, "controller", None) is None and getattr(args, "control_period", None) is None:
        files = [*default_files, *files]
    flags = {}
    for attr, key in (("controller", "control.controller"), ("control_period", "control.period"),
                      ("segments", "grid.segments"), ("dt", "grid.dt"), ("output_period", "output.period"),
                      ("integrator", "grid.integrator")):
        value = getattr(args, attr, None)
        if value is not None:
            flags[key] = value
    faults = getattr(args, "faults", None)
    if faults is not None:
        from ..faults import read_file  # only with a faults file (the schedule: no numba, no kernel)

        read_file(faults)  # a bad faults file is one line before anything runs
        flags["faults.file"] = str(Path(faults).resolve())
    params = merge(load_params(files, args.set), flags, "command line")
    if params["faults.file"] and faults is None:
        from ..faults import read_file

        read_file(str(params["faults.file"]))
    return params
