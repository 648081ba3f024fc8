"""Late samples of realtime riser-hil runs, several variants interleaved in one sitting (figures, no assertions).

    .venv/bin/python bench/realtime.py [--seconds 60] [--repeats 2] [--variants base sensors ...]
                                        [--before REV] [--after REV] [--rev-variants V ...]
    make bench-live     # the live view's cases: base live client composed1k client1k layout1k, 30 s runs

Every variant is riser-hil in realtime at a real-time factor of 1 with its defaults (adaptive_inverse_hil at
100 Hz, thruster.yaml) plus what the variant adds; the variants run A B C A B C ... so that the load of the
machine falls on all of them alike. A sample is late when its thrust has not reached the plant by the next
sample instant (summary.json, hil.plant). Beside the late samples, the CPU per sample (user + sys of every
thread, /proc/<pid>/stat, from the plant's first sample to its last, as bench/cpu.py reads it) of the rig's
processes (launcher, nodes, recorder) and of the bridge: a measure of what a variant costs the rig that the
machine's other tenants disturb far less than they disturb the late samples.

Variants:
  base          the defaults (signed commands, differences);
  sensors       + sensors.yaml (noisy, held, late sensors; the Kalman estimator in the controller);
  live          + --live (the Foxglove bridge, no client);
  client        + --live and Foxglove's npm client subscribed to every channel (needs `make js-deps`);
  composed1k    --composed, adaptive_inverse_sd at 1 kHz;
  live1k        composed1k + --live (no client);
  client1k      composed1k + --live and the client on every channel;
  layout1k      composed1k + --live and the client on the topics of the shipped layout (bags/foxglove_layout.json).
`--before REV --after REV` adds `base` (and `composed1k` when it is among the variants; `--rev-variants` chooses
others) at two revisions of this repository, each from its own git worktree (PYTHONPATH points at it; the venv
is this checkout's): a change's before/after figures in one sitting, e.g. `--before a684f3f^ --after a684f3f`
for signed commands.
Traffic stays on loopback. The machine may be shared: the load average is printed beside every run.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CLIENT = REPO / "tests" / "js" / "live_client.cjs"  # Foxglove's npm client (tests/js; `make js-deps`)
from riser_plant.live_node import LiveProcess, layout_topics  # noqa: E402
from cpu import follow  # noqa: E402  (bench/cpu.py: CPU of every process of the run when sampling starts and ends)

HIL_1K = ("--composed", "--controller", "adaptive_inverse_sd", "--control-period", "0.001")
# name: (riser-hil arguments, --live, client: "" none, "all" every channel, "layout" the shipped layout's topics)
VARIANTS: dict[str, tuple[tuple[str, ...], bool, str]] = {
    "base": ((), False, ""),
    "sensors": (("--params", "thruster.yaml", "sensors.yaml"), False, ""),
    "live": ((), True, ""),
    "client": ((), True, "all"),
    "composed1k": (HIL_1K, False, ""),
    "live1k": (HIL_1K, True, ""),
    "client1k": (HIL_1K, True, "all"),
    "layout1k": (HIL_1K, True, "layout"),
}
LAYOUT = REPO / "bags" / "foxglove_layout.json"
PACKAGES = ("src", "riser_plant", "riser_controller", "riser_msgs_py")


def worktree(rev: str, into: Path) -> Path:
    """A detached worktree of REV with its kernels compiled (so that compiling is not part of the run)."""
    subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(into), rev], check=True,
                   capture_output=True)
    env = dict(os.environ, PYTHONPATH=pythonpath(into))
    subprocess.run([sys.executable, "-m", "riser_core.compile_all"], env=env, cwd=into, check=False,
                   capture_output=True)
    return into


def pythonpath(tree: Path) -> str:
    return os.pathsep.join(str(tree / p) for p in PACKAGES)


def hil_module(tree: Path) -> str:
    """riser-hil's module in that tree (it moved into bringup/ with the house)."""
    return ("riser_plant.bringup.hil" if (tree / "riser_plant" / "riser_plant" / "bringup" / "hil.py").exists()
            else "riser_plant.hil")


def run(out: Path, domain: int, seconds: float, args: tuple[str, ...], live: bool, client: str,
        tree: Path | None) -> dict:
    """One realtime riser-hil run: its summary's late samples and sensor-to-thrust p99."""
    out.parent.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR=str(out.parent / f"{out.name}_roslog"))
    if tree is not None:
        env["PYTHONPATH"] = pythonpath(tree)
    cmd = [sys.executable, "-m", hil_module(tree or REPO), "--mode", "realtime", "--duration", str(seconds),
           "--no-figures", "--out", str(out), *args, *(["--live", "0"] if live else [])]
    err = open(out.parent / f"{out.name}.err", "w")
    hil = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=err, stdin=subprocess.DEVNULL,
                           cwd=tree or REPO)
    viewer = None
    try:
        if client:
            url = LiveProcess(hil, out / "logs" / "live.log").url(timeout=120.0)  # riser-hil's bridge, --live 0
            if url is None:
                raise SystemExit(f"riser-hil's bridge never listened (riser-hil status {hil.poll()})")
            node_env = dict(env, NODE_PATH=str(REPO / ".venv" / "js" / "node_modules"))
            sink = open(out.parent / f"{out.name}.client.jsonl", "w")
            which = [] if client == "all" else ["topics=" + ",".join(sorted(layout_topics(json.loads(LAYOUT.read_text()))))]
            viewer = subprocess.Popen([shutil.which("node") or "node", str(CLIENT), url, str(seconds + 30), *which],
                                      env=node_env, stdout=sink, stderr=subprocess.DEVNULL)
            sink.close()
        snaps = follow(hil, out / "logs" / ("twin.log" if "--composed" in args else "plant.log"))
        status = hil.returncode
    finally:
        if viewer is not None:
            viewer.terminate()
            viewer.wait(timeout=30)
        if hil.poll() is None:
            hil.kill()
            hil.wait()
        err.close()
    if status != 0:
        raise SystemExit(f"riser-hil failed ({status}): {(out.parent / f'{out.name}.err').read_text()[-2000:]}")
    plant = json.loads((out / "summary.json").read_text())["hil"]["plant"]
    if len(snaps) != 2:
        raise SystemExit(f"riser-hil ended without the plant logging its start and end of sampling ({out / 'logs'})")
    first, last = snaps
    spent = {role: sum(last[role]) - sum(first.get(role, (0.0, 0.0))) for role in last}
    samples = int(plant["samples"])
    return {"late": int(plant["late_samples"]), "samples": samples, "p99_ms": 1e3 * float(plant["latency_p99"]),
            "rig_ms": 1e3 * sum(v for role, v in spent.items() if role != "live") / samples,
            "live_ms": 1e3 * spent.get("live", 0.0) / samples}


def line(label: str, r: dict, load: float | None = None) -> str:
    share = 100.0 * r["late"] / max(1, r["samples"])
    tail = "" if load is None else f"  (load {load:.2f})"
    return (f"  {label:<24} late {r['late']:>5} of {r['samples']:>7} ({share:6.3f} %), "
            f"sensor-to-thrust p99 {r['p99_ms']:7.3f} ms, CPU per sample: rig {r['rig_ms']:.3f} ms, "
            f"bridge {r['live_ms']:.3f} ms{tail}")


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seconds", type=float, default=60.0, help="simulated (= wall) seconds per run")
    p.add_argument("--repeats", type=int, default=2, help="runs of each variant")
    p.add_argument("--variants", nargs="+", default=["base", "sensors", "live", "client"], choices=sorted(VARIANTS))
    p.add_argument("--before", metavar="REV", help="also run base (and composed1k) at this revision (with --after)")
    p.add_argument("--after", metavar="REV", help="also run base (and composed1k) at this revision (with --before)")
    p.add_argument("--rev-variants", nargs="+", choices=sorted(VARIANTS), metavar="VARIANT",
                   help="the variants run at --before and --after (default: base, and composed1k when it is among "
                        "--variants)")
    args = p.parse_args(argv)
    if (args.before is None) != (args.after is None):
        p.error("--before and --after go together")
    if any(VARIANTS[v][2] for v in args.variants) and not (REPO / ".venv" / "js" / "node_modules").is_dir():
        raise SystemExit("the npm client is not installed: run `make js-deps` first")
    with tempfile.TemporaryDirectory(prefix="bench_realtime_") as tmp:
        cases: list[tuple[str, tuple[str, ...], bool, str, Path | None]] = [
            (v, *VARIANTS[v], None) for v in args.variants]
        for tag, rev in (("before", args.before), ("after", args.after)):
            if rev is not None:
                tree = worktree(rev, Path(tmp) / tag)
                at_rev = args.rev_variants or ["base", *(["composed1k"] if "composed1k" in args.variants else [])]
                cases += [(f"{v} @ {rev}", *VARIANTS[v], tree) for v in at_rev]
        results: dict[str, list[dict]] = {c[0]: [] for c in cases}
        domain = 170  # 170..184: no test file uses them
        print(f"realtime riser-hil, {args.seconds:g} s per run, {args.repeats} runs per variant, interleaved "
              f"({os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at start):", flush=True)
        try:
            for k in range(args.repeats):
                for label, extra, live, client, tree in cases:
                    load = os.getloadavg()[0]
                    r = run(Path(tmp) / "runs" / f"r{k}_{domain}", domain, args.seconds, extra, live, client, tree)
                    domain = 170 + (domain - 169) % 15
                    results[label].append(r)
                    print(line(f"{label} (run {k + 1})", r, load), flush=True)
        finally:
            for tag in ("before", "after"):
                if (Path(tmp) / tag).exists():
                    subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(Path(tmp) / tag)],
                                   capture_output=True)
        print("totals:")
        for label, rs in results.items():
            print(line(label, {"late": sum(r["late"] for r in rs), "samples": sum(r["samples"] for r in rs),
                               "p99_ms": max(r["p99_ms"] for r in rs),
                               "rig_ms": statistics.median(r["rig_ms"] for r in rs),
                               "live_ms": statistics.median(r["live_ms"] for r in rs)}))
        print("(totals: late samples summed, p99 the largest, CPU per sample the median of the runs)")
        print(f"load average at the end {os.getloadavg()[0]:.2f} (other work on the machine counts in every case)")


if __name__ == "__main__":
    main()
