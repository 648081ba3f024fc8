"""Run `make test` from fresh clones of this repository N times and report each run: pass/fail, wall time, the
suite's own time and counts, and the slowest tests.

    python bench/suite.py                    # 5 runs on a quiet machine
    python bench/suite.py --runs 2 --busy    # 2 runs with one core kept busy by an unrelated process
    python bench/suite.py --keep             # keep the clones (default: removed after each run)
    python bench/suite.py --runs 7 --busy-last 2 --rev HEAD   # the proof: 5 quiet, then 2 busy, of one commit

Each run clones the repository into a new temporary folder and checks out --rev (default HEAD, resolved to its
commit once at the start, so commits made while the runs go on do not change what is measured): committed work
only, as CI sees it; the venv is built from the lock every time, exactly as `.ci/run` does. `--busy` starts `python -c "while True: pass"` for the
duration of each run and stops it afterwards. The output ends with a Markdown table (one row a run) and the
15 slowest tests of every run, as `make test` prints them (`--durations=15`). A failed run's pytest temporary
folder (every test's node logs, bags and outputs) is copied next to its log, as runN-tmp. Each row also gives
the share of this VM's CPU time the host took during the run (steal, /proc/stat): on a shared host it moves the
same commit's `make test` by a factor of two within an hour.
"""
from __future__ import annotations

import argparse
import getpass
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "support"))
from host_cpu import cpu_times, steal_share  # noqa: E402  (standard library only)

# pytest's closing line of each phase (-q: no rule of '=' around it): "3 failed, 410 passed, ... in 412.3s (0:06:52)",
# or one with skipped tests only ("3 skipped, 649 deselected in 49.9s": the timing phase on a host that took the CPU)
SUMMARY = re.compile(r"^=*\s*(?P<text>\d+ (passed|failed|errors?|skipped|deselected)[^\n]*?) in (?P<secs>[\d.]+)s", re.M)
SLOW_LINE = re.compile(r"^(?P<secs>[\d.]+)s (?P<what>call|setup|teardown)\s+(?P<test>\S+)", re.M)


@dataclass
class Run:
    index: int
    busy: bool
    status: int = -1
    wall_s: float = 0.0
    suite_s: float = float("nan")
    counts: str = ""
    slowest: list[str] = field(default_factory=list)
    log: Path | None = None
    kept_tmp: Path | None = None  # a failed run's pytest temporary folder, copied (keep_pytest_tmp)
    steal: float = float("nan")  # the host's share of this VM's CPU time during the run (host_cpu.steal_share)


def clone(dest: Path, commit: str) -> None:
    subprocess.run(["git", "clone", "--quiet", str(REPO), str(dest)], check=True)
    subprocess.run(["git", "-C", str(dest), "checkout", "--quiet", commit], check=True)


def resolve(rev: str) -> str:
    """The commit `rev` names in this repository, or SystemExit with git's message."""
    res = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--verify", f"{rev}^{{commit}}"], capture_output=True,
                         text=True)
    if res.returncode != 0:
        raise SystemExit(f"bench/suite.py: --rev {rev}: not a commit of {REPO} ({res.stderr.strip()})")
    return res.stdout.strip()


def one_run(index: int, busy: bool, keep: bool, logs: Path, commit: str) -> Run:
    run = Run(index, busy)
    work = Path(tempfile.mkdtemp(prefix=f"suite-run{index}-"))
    hog = None
    try:
        clone(work / "repo", commit)
        if busy:
            hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        run.log = logs / f"run{index}.log"
        t0, jiffies = time.monotonic(), cpu_times()
        with open(run.log, "w") as fh:
            run.status = subprocess.run(["make", "test"], cwd=work / "repo", stdout=fh, stderr=subprocess.STDOUT,
                                        stdin=subprocess.DEVNULL).returncode
        run.wall_s = time.monotonic() - t0
        run.steal = steal_share(jiffies)
    finally:
        if hog is not None:
            hog.kill()
            hog.wait()
        if run.status != 0:
            run.kept_tmp = keep_pytest_tmp(logs / f"run{index}-tmp")
        if not keep:
            shutil.rmtree(work, ignore_errors=True)
    text = run.log.read_text(errors="replace")
    found = list(SUMMARY.finditer(text))  # one per phase of make test (parallel, then the timing tests)
    if found:
        run.counts = " + ".join(m["text"].strip("= ") for m in found)
        run.suite_s = sum(float(m["secs"]) for m in found)
    run.slowest = [f"{m['secs']}s {m['what']} {m['test']}" for m in SLOW_LINE.finditer(text)][:15]
    return run


def keep_pytest_tmp(dest: Path) -> Path | None:
    """Copy the temporary folder of the pytest session that ran last (pytest's `pytest-current`: the failing
    phase's, since make stops at the first failing one) to `dest`: every test's node logs, bags and run folders,
    which pytest itself deletes three sessions later. Returns `dest`, or None if there is none to copy."""
    current = Path(tempfile.gettempdir()) / f"pytest-of-{getpass.getuser()}" / "pytest-current"
    if not current.exists():
        return None
    try:
        shutil.copytree(current.resolve(), dest, symlinks=True, ignore_dangling_symlinks=True, dirs_exist_ok=True)
    except shutil.Error:
        pass  # a socket or a file that vanished meanwhile: the rest is copied
    return dest


def table(runs: list[Run]) -> str:
    rows = ["| run | load | host steal | result | make test wall | suite | counts |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in runs:
        result = "pass" if r.status == 0 else f"FAIL (exit {r.status})"
        rows.append(f"| {r.index} | {'one core busy' if r.busy else 'quiet'} | {100 * r.steal:.0f} % | {result} | "
                    f"{r.wall_s / 60:.2f} min | {r.suite_s:.0f} s | {r.counts} |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5, help="how many runs (default 5)")
    ap.add_argument("--busy", action="store_true", help="keep one core busy with an unrelated process during each run")
    ap.add_argument("--busy-last", type=int, default=0, metavar="K",
                    help="keep one core busy during the last K runs only (the proof: --runs 7 --busy-last 2)")
    ap.add_argument("--rev", default="HEAD", help="the commit every run checks out (default HEAD, resolved at start)")
    ap.add_argument("--keep", action="store_true", help="keep each run's clone")
    ap.add_argument("--logs", type=Path, default=REPO / "results" / "suite", help="where each run's log goes")
    args = ap.parse_args(argv)
    if args.runs < 1:
        ap.error(f"--runs must be at least 1, got {args.runs}")
    if not 0 <= args.busy_last <= args.runs:
        ap.error(f"--busy-last must be between 0 and --runs ({args.runs}), got {args.busy_last}")
    commit = resolve(args.rev)
    print(f"{args.runs} runs of {commit[:12]} ({args.rev})", flush=True)
    args.logs.mkdir(parents=True, exist_ok=True)
    runs = []
    for i in range(1, args.runs + 1):
        r = one_run(i, args.busy or i > args.runs - args.busy_last, args.keep, args.logs, commit)
        runs.append(r)
        kept = f"; its tests' folders in {r.kept_tmp}" if r.kept_tmp is not None else ""
        print(f"run {i}: exit {r.status}, {r.wall_s:.0f} s wall, suite {r.suite_s:.0f} s, host steal "
              f"{100 * r.steal:.0f} %, {r.counts}  (log {r.log}{kept})", flush=True)
    print()
    print(table(runs))
    for r in runs:
        print(f"\nrun {r.index}, slowest tests:")
        for line in r.slowest:
            print(f"  {line}")
    return 0 if all(r.status == 0 for r in runs) else 1


if __name__ == "__main__":
    raise SystemExit(main())
