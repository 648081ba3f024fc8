"""`make bench-cpu`: CPU per control sample of every process of the HIL graph, per configuration.

    python bench/cpu.py [--quick] [--repeat N] [--only REGEX] [--check | --write-baseline] [--json FILE]

Configurations (riser-hil --mode realtime --rtf 1, adaptive_inverse_hil on thruster.yaml, --no-figures):
three processes (plant, backlash_actuator, controller), composed (`--composed`: riser-twin, one process) and
the Modbus driver (`--actuator modbus`: plant, controller, modbus_thruster and riser-thruster-emulator); each
at 100 Hz (control.period 10 ms) and 1 kHz (1 ms), with the recorder off and on (`--record BAG`).

How a figure is made: every process of a run is found among riser-hil's descendants by its `python -m MODULE`
command line, and its CPU time is read from its own accounting, /proc/<pid>/stat utime + stime (all threads:
the DDS threads included), twice: when the plant logs "graph connected" (it starts sampling: what came before
is the interpreter, imports, numba cache loads and discovery, whose length varies with the machine's load)
and when it logs "run complete" (the end of the last sample; what follows is shutdown and writing results).
Each configuration runs twice, for a short and a long simulated duration, so that what the first samples
cost once (DDS histories filling, the first wake-ups) cancels too: (CPU long - CPU short) / (samples long -
samples short) is the marginal CPU per sample. riser-hil itself (the launcher: the monitor that collects the trace) is one of the processes.
Late samples and the round-trip latency p99 are the plant's own figures (summary.json of the long run); the
start-up is riser-hil's (process start to the first sample, both runs' median).

CPU time, not wall time, is what is measured, so the figures are usable on a shared machine; late samples
and latencies are not (another process on the same cores makes a sample late). --repeat N runs every pair
N times and reports medians.

--check compares the total CPU per sample of each configuration against bench/cpu_baseline.json and names
every configuration that got more expensive than baseline x (1 + --tolerance) + --slack ms; exit status 1 if
any did. --write-baseline writes that file from this run. Prints figures; asserts nothing else.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from riser_plant.graph import NODES

REPO = Path(__file__).resolve().parents[1]
BASELINE = REPO / "bench" / "cpu_baseline.json"
CLK_TCK = os.sysconf("SC_CLK_TCK")
# python -m MODULE of each process of the graph -> its name in the tables
ROLES = {"riser_plant.plant_node": "plant", "riser_plant.drivers.backlash_actuator": "actuator",
         "riser_controller.controller_node": "controller", "riser_plant.bringup.twin": "twin",
         "riser_plant.drivers.modbus.thruster": "modbus_thruster", "riser_plant.drivers.modbus.emulator": "emulator",
         "riser_plant.bagtools.recorder_node": "recorder", "riser_plant.bringup.hil": "launcher",
         "riser_plant.live_node": "live"}
ORDER = ("launcher", "plant", "actuator", "controller", "twin", "modbus_thruster", "emulator", "recorder", "live")
GRAPHS = {"3proc": (), "composed": ("--composed",), "modbus": ("--actuator", "modbus")}
RATES = {"100hz": ("0.01", 100.0), "1khz": ("0.001", 1000.0)}
# simulated seconds (short, long) of the pair: the difference is the measured stretch
DURATIONS = {"100hz": (4.0, 14.0), "1khz": (3.0, 8.0)}
QUICK = {"100hz": (2.0, 6.0), "1khz": (2.0, 4.0)}


@dataclass
class Config:
    name: str
    graph: str
    rate: str
    record: bool

    def args(self) -> list[str]:
        period, _ = RATES[self.rate]
        return ["--mode", "realtime", "--rtf", "1", "--params", "thruster.yaml", "--control-period", period,
                "--no-figures", *GRAPHS[self.graph]]


def configs() -> list[Config]:
    out = []
    for graph in GRAPHS:
        for rate in RATES:
            for record in (False, True):
                out.append(Config(f"{graph}-{rate}{'-rec' if record else ''}", graph, rate, record))
    return out


def cpu_seconds(pid: int) -> tuple[float, float] | None:
    """(user, sys) CPU seconds of process pid, all its threads (/proc/<pid>/stat fields 14, 15)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return int(fields[11]) / CLK_TCK, int(fields[12]) / CLK_TCK


def descendants(pid: int) -> list[int]:
    """Every process below pid (children of children too), from /proc/<pid>/task/*/children."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            for task in os.listdir(f"/proc/{p}/task"):
                with open(f"/proc/{p}/task/{task}/children") as fh:
                    kids = [int(k) for k in fh.read().split()]
                out += kids
                todo += kids
        except OSError:
            continue
    return out


# a node riser-hil forked (riser_plant/bringup/forked.py) has the launcher's command line and its node name as
# its process name (comm: 15 bytes): the graph's node names (riser_plant.graph) mapped to their modules' roles
FORKED_ROLES = {**{name[:15]: ROLES[module] for name, (module, _) in NODES.items()}, "twin": "twin"}


def role_of(pid: int) -> str | None:
    try:
        with open(f"/proc/{pid}/comm") as fh:
            comm = fh.read().strip()
        with open(f"/proc/{pid}/cmdline", "rb") as fh:
            cmd = fh.read().split(b"\0")
    except OSError:
        return None
    if comm in FORKED_ROLES:
        return FORKED_ROLES[comm]
    for module, role in ROLES.items():
        if module.encode() in cmd:
            return role
    return None


@dataclass
class Run:
    """One riser-hil run: CPU seconds (user, sys) per process at the end of the last sample, the plant's figures."""

    cpu: dict[str, tuple[float, float]] = field(default_factory=dict)
    samples: int = 0
    late: int = 0
    p99_ms: float = float("nan")
    startup_s: float = float("nan")


def snapshot(launcher: int) -> dict[str, tuple[float, float]]:
    """(user, sys) CPU seconds of every process of the run by role, now. The roles are read now, not when a
    child appears: between fork and exec a child's command line is its parent's."""
    snap: dict[str, tuple[float, float]] = {}
    for pid in (launcher, *descendants(launcher)):
        role, c = role_of(pid), cpu_seconds(pid)
        if role is not None and c is not None:
            u, s = snap.get(role, (0.0, 0.0))
            snap[role] = (u + c[0], s + c[1])
    return snap


def follow(proc: subprocess.Popen, plant_log: Path) -> list[dict[str, tuple[float, float]]]:
    """The CPU snapshots of a run: when the plant starts sampling and when it has closed the last sample."""
    snaps: list[dict[str, tuple[float, float]]] = []
    offset, started, done = 0, False, False
    while proc.poll() is None and not done:
        time.sleep(0.02)
        if plant_log.is_file():
            with open(plant_log, "rb") as fh:
                fh.seek(offset)
                chunk = fh.read()
            tail = chunk.rfind(b"\n")
            if tail >= 0:
                started = started or b"graph connected" in chunk[:tail + 1]
                done = b"run complete" in chunk[:tail + 1]
                offset += tail + 1
        if (started and not snaps) or done:
            snaps.append(snapshot(proc.pid))
    proc.wait()
    return snaps


def run_once(cfg: Config, duration: float, tmp: Path, domain: int, env_extra: dict) -> Run:
    """riser-hil of cfg for `duration` simulated seconds; the CPU of each process when the plant finished."""
    out = tmp / f"{cfg.name}_{duration:g}_{time.monotonic_ns()}"
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR=str(tmp / "roslog"), **env_extra)
    cmd = [sys.executable, "-m", "riser_plant.bringup.hil", *cfg.args(), "--duration", f"{duration:g}", "--out",
           str(out)]
    if cfg.record:
        cmd += ["--record", str(out) + "_bag"]
    log_name = "twin.log" if cfg.graph == "composed" else "plant.log"
    plant_log = out / "logs" / log_name
    with open(tmp / f"{out.name}.log", "w") as log:
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    try:
        snaps = follow(proc, plant_log)
    finally:  # interrupted (Ctrl-C, SIGTERM): the run's graph does not outlive the bench
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    done = len(snaps) == 2
    if proc.returncode != 0 or not done:
        text = (tmp / f"{out.name}.log").read_text(errors="replace")[-1500:]
        raise SystemExit(f"bench-cpu: {cfg.name} ({duration:g} s) failed (exit {proc.returncode}):\n{text}")
    plant = json.loads((out / "summary.json").read_text())["hil"]
    figures = plant["plant"]
    first, last = snaps
    cpu = {role: (u - first.get(role, (0.0, 0.0))[0], s - first.get(role, (0.0, 0.0))[1])
           for role, (u, s) in last.items()}
    return Run(cpu, int(figures["samples"]), int(figures["late_samples"]), 1e3 * float(figures["latency_p99"]),
               float(plant.get("startup_s", float("nan"))))


@dataclass
class Figures:
    """One configuration's result: marginal CPU per sample [ms] per process (user+sys, user, sys), late share."""

    per_process: dict[str, float]
    user: dict[str, float]
    sys: dict[str, float]
    total: float
    late_pct: float
    p99_ms: float
    startup_s: float
    samples: int


def marginal(short: Run, long: Run) -> Figures:
    n = long.samples - short.samples
    if n <= 0:
        raise SystemExit(f"bench-cpu: the long run has no more samples than the short one ({long.samples}, "
                         f"{short.samples})")
    per, user, sys_ = {}, {}, {}
    for role in long.cpu:
        lu, ls = long.cpu[role]
        su, ss = short.cpu.get(role, (0.0, 0.0))
        user[role], sys_[role] = 1e3 * (lu - su) / n, 1e3 * (ls - ss) / n
        per[role] = user[role] + sys_[role]
    return Figures(per, user, sys_, sum(per.values()), 100.0 * long.late / max(1, long.samples), long.p99_ms,
                   statistics.median([short.startup_s, long.startup_s]), n)


def median_figures(runs: list[Figures]) -> Figures:
    if len(runs) == 1:
        return runs[0]
    roles = sorted({r for f in runs for r in f.per_process})

    def med(key):
        return {r: statistics.median(getattr(f, key).get(r, 0.0) for f in runs) for r in roles}

    per = med("per_process")
    return Figures(per, med("user"), med("sys"), statistics.median(f.total for f in runs),
                   statistics.median(f.late_pct for f in runs), statistics.median(f.p99_ms for f in runs),
                   statistics.median(f.startup_s for f in runs), runs[0].samples)


def table(results: dict[str, Figures]) -> str:
    roles = [r for r in ORDER if any(r in f.per_process for f in results.values())]
    head = "| configuration | " + " | ".join(roles) + " | total ms/sample | late % | p99 ms | start-up s |"
    lines = [head, "|" + " --- |" * (len(roles) + 5)]
    for name, f in results.items():
        cells = [f"{f.per_process[r]:.3f}" if r in f.per_process else "-" for r in roles]
        lines.append(f"| {name} | " + " | ".join(cells) + f" | **{f.total:.3f}** | {f.late_pct:.2f} | "
                     f"{f.p99_ms:.2f} | {f.startup_s:.2f} |")
    return "\n".join(lines)


def git_commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def check(results: dict[str, Figures], baseline: dict, tolerance: float, slack: float) -> list[str]:
    """Configurations whose total CPU per sample exceeds baseline x (1 + tolerance) + slack [ms]."""
    worse = []
    for name, f in results.items():
        base = baseline.get("configurations", {}).get(name)
        if base is None:
            print(f"check: {name}: not in the baseline", flush=True)
            continue
        limit = base["total_ms"] * (1.0 + tolerance) + slack
        verdict = "MORE EXPENSIVE" if f.total > limit else "ok"
        print(f"check: {name}: {f.total:.3f} ms/sample, baseline {base['total_ms']:.3f} (limit {limit:.3f}): "
              f"{verdict}", flush=True)
        if f.total > limit:
            worse.append(name)
    return worse


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs (development; noisier figures)")
    ap.add_argument("--repeat", type=int, default=1, help="run every pair N times, report medians (default 1)")
    ap.add_argument("--only", default="", metavar="REGEX", help="only the configurations whose name matches")
    ap.add_argument("--check", action="store_true", help=f"compare with {BASELINE.relative_to(REPO)}")
    ap.add_argument("--write-baseline", action="store_true", help=f"write {BASELINE.relative_to(REPO)}")
    ap.add_argument("--tolerance", type=float, default=0.3, help="--check: relative tolerance (default 0.3)")
    ap.add_argument("--slack", type=float, default=0.05, help="--check: absolute slack [ms/sample] (default 0.05)")
    ap.add_argument("--json", type=Path, help="also write the figures to this file")
    ap.add_argument("--set-env", action="append", default=[], metavar="KEY=VALUE",
                    help="environment of riser-hil and its nodes (e.g. RISER_EXECUTOR=single), repeatable")
    args = ap.parse_args()
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))  # the finally of run_once runs
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")
    env_extra = dict(kv.split("=", 1) for kv in args.set_env)
    chosen = [c for c in configs() if re.search(args.only, c.name)]
    if not chosen:
        ap.error(f"--only {args.only!r}: no configuration matches; they are {', '.join(c.name for c in configs())}")
    durations = QUICK if args.quick else DURATIONS
    tmp = Path(tempfile.mkdtemp(prefix="bench_cpu_"))
    domain = int(os.environ.get("RISER_BENCH_DOMAIN", "151"))
    import importlib.util

    spec = importlib.util.find_spec("riser_plant")  # PYTHONPATH may point at another tree (a before/after pair)
    where = Path(spec.origin).parents[1] if spec is not None and spec.origin else "?"
    print(f"# bench-cpu: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the start, commit "
          f"{git_commit()} (riser_plant from {where}), {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; "
          f"CPU per sample = (CPU long run - "
          f"CPU short run) / (samples long - samples short), user+sys per process [ms]; durations (s) "
          f"{durations}", flush=True)
    results: dict[str, Figures] = {}
    for cfg in chosen:
        short_s, long_s = durations[cfg.rate]
        reps = []
        for _ in range(args.repeat):
            short = run_once(cfg, short_s, tmp, domain, env_extra)
            long = run_once(cfg, long_s, tmp, domain, env_extra)
            reps.append(marginal(short, long))
        f = results[cfg.name] = median_figures(reps)
        parts = ", ".join(f"{r} {f.per_process[r]:.3f}" for r in ORDER if r in f.per_process)
        print(f"{cfg.name:18s} total {f.total:6.3f} ms/sample ({parts}); late {f.late_pct:.2f} %, p99 "
              f"{f.p99_ms:.2f} ms, start-up {f.startup_s:.2f} s; load {os.getloadavg()[0]:.1f}", flush=True)
    print()
    print(table(results))
    print(f"\nload average {os.getloadavg()[0]:.1f} at the end")
    doc = {"commit": git_commit(), "riser_plant": str(where), "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "machine": f"{platform.node()} {os.cpu_count()} cores", "quick": args.quick, "repeat": args.repeat,
           "configurations": {name: {"total_ms": round(f.total, 4),
                                     "per_process_ms": {r: round(v, 4) for r, v in f.per_process.items()},
                                     "user_ms": {r: round(v, 4) for r, v in f.user.items()},
                                     "sys_ms": {r: round(v, 4) for r, v in f.sys.items()},
                                     "late_pct": round(f.late_pct, 3), "p99_ms": round(f.p99_ms, 3),
                                     "startup_s": round(f.startup_s, 3), "samples_measured": f.samples}
                              for name, f in results.items()}}
    if args.json:
        args.json.write_text(json.dumps(doc, indent=1) + "\n")
    status = 0
    if args.check:
        if not BASELINE.is_file():
            print(f"bench-cpu: --check: {BASELINE} does not exist (make it with --write-baseline)", file=sys.stderr)
            return 2
        worse = check(results, json.loads(BASELINE.read_text()), args.tolerance, args.slack)
        if worse:
            print(f"more expensive than the baseline: {', '.join(worse)}")
            status = 1
        else:
            print("no configuration more expensive than the baseline")
    if args.write_baseline:
        BASELINE.write_text(json.dumps(doc, indent=1) + "\n")
        print(f"wrote {BASELINE}")
    return status


if __name__ == "__main__":
    sys.exit(main())
