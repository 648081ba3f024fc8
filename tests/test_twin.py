"""riser-twin / riser-hil --composed: plant, actuator and controller in one process, as real processes.

Domains 180-199 (other test files use lower ranges). No wall-time asserts: counts, stamps and values."""
from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hil_checks import LOCKSTEP_EQUALITY_ARGS, assert_reproduces_headless
from riser_core.outputs import read_trace

HIL = [sys.executable, "-m", "riser_plant.hil"]
_domains = itertools.count(180 + (os.getpid() % 4) * 5)
CONTROL = ("/riser/sensors/displacement", "/riser/sensors/slope", "/riser/sensors/shear", "/riser/command",
           "/riser/thrust")


def twin_env(tmp: Path) -> dict:
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(180 + next(_domains) % 20), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR=str(tmp / "roslog"))
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


def riser_hil(tmp: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    res = subprocess.run(HIL + list(args), env=twin_env(tmp), capture_output=True, text=True, timeout=timeout, cwd=tmp)
    assert res.returncode == 0, res.stderr + res.stdout
    return res


def test_composed_lockstep_run_reproduces_the_headless_run_to_the_last_bit(tmp_path):
    res = riser_hil(tmp_path, *LOCKSTEP_EQUALITY_ARGS, "--composed", "--out", str(tmp_path / "hil"))
    assert_reproduces_headless(tmp_path / "hil")
    # one process ran the three nodes (and riser-hil reports its start-up)
    assert set(json.loads((tmp_path / "hil" / "logs" / "pids.json").read_text())) == {"twin"}
    log = (tmp_path / "hil" / "logs" / "twin.log").read_text()
    assert "twin: nodes ready: plant, backlash_actuator, controller in one process" in log
    summary = json.loads((tmp_path / "hil" / "summary.json").read_text())
    assert summary["hil"]["composed"] is True and summary["hil"]["startup_s"] > 0
    assert "start-up " in res.stdout


def test_composed_realtime_run_closes_every_sample_and_writes_every_output_period(tmp_path):
    riser_hil(tmp_path, "--composed", "--mode", "realtime", "--rtf", "1", "--controller", "he2011",
              "--control-period", "0.001", "--duration", "2", "--no-figures", "--out", str(tmp_path / "rt"))
    summary = json.loads((tmp_path / "rt" / "summary.json").read_text())
    assert summary["hil"]["plant"]["samples"] == 2000
    late = summary["hil"]["plant"]["late_samples"]
    assert late < 1000  # counted, never waited for; a plant that closes samples before their thrust gets ~all
    trace = read_trace(tmp_path / "rt" / "trace.csv")  # every output period, stamped in simulation time
    assert np.array_equal(trace["t"], np.arange(41) * 50_000_000 / 1e9)
    assert "run complete: t = 2 s, 2000 samples" in (tmp_path / "rt" / "logs" / "twin.log").read_text()


def _content(bag, topic: str) -> list:
    """A topic's messages in order: raw CDR bytes, except the metrics (their timing fields are wall clock)."""
    from riser_core.layouts import TIMING

    if topic != "/riser/plant/metrics":
        return [bytes(data) for t, _, data in bag.messages([topic])]
    wall = {"wall", "latency_p50", "latency_p99", "latency_max", "latency_mean"} & set(TIMING.names)
    return [(m.header.stamp.sec, m.header.stamp.nanosec,
             [(n, v) for n, v in zip(m.name, m.position) if n not in wall]) for _, m in bag.decoded(topic)]


def test_a_recorder_in_another_process_records_a_composed_run_like_a_three_process_one(tmp_path):
    """riser-hil --record runs the recorder as its own process: the composed run's bag has every sample of
    every control topic, and the same topics, counts, stamps and values as the bag of a three-process run."""
    from riser_plant import rosbag2

    bags = {}
    for label, extra in (("composed", ("--composed",)), ("three", ())):
        out = tmp_path / label
        riser_hil(tmp_path, "--mode", "lockstep", "--controller", "adaptive_inverse_sd", "--control-period", "0.001",
                  "--duration", "1", "--no-figures", "--out", str(out), "--record", str(out / "bag"), *extra)
        bags[label] = rosbag2.open_bag(out / "bag")
    composed, three = bags["composed"], bags["three"]
    assert composed.complete, composed.problem
    for topic in CONTROL:  # every sample, from 0 on
        stamps = [rosbag2.stamp_ns(m) for _, m in composed.decoded(topic)]
        assert sorted(set(stamps)) == [k * 1_000_000 for k in range(1000)], topic
    assert set(composed.topics) == set(three.topics)
    resent = any("re-sending" in (tmp_path / lbl / "logs" / f).read_text()
                 for lbl, f in (("composed", "twin.log"), ("three", "plant.log")))
    for topic in composed.topics:
        a, b = _content(composed, topic), _content(three, topic)
        if resent and topic != "/riser/plant/metrics":  # a re-sent sample is answered again: compare distinct ones
            a, b = list(dict.fromkeys(a)), list(dict.fromkeys(b))
        assert len(a) == len(b), (topic, len(a), len(b))
        assert a == b, topic
        ta, tb = composed.topics[topic], three.topics[topic]
        assert (ta.msgtype, ta.qos, ta.type_hash) == (tb.msgtype, tb.qos, tb.type_hash), topic


@pytest.mark.parametrize("module", ["riser_plant.twin"])
def test_riser_twin_refuses_a_bad_parameter_with_one_line(tmp_path, module):
    res = subprocess.run([sys.executable, "-m", module, "--ros-args", "-p", "grid.dt:=0.5"], env=twin_env(tmp_path),
                         capture_output=True, text=True, timeout=120)
    out = res.stdout + res.stderr
    assert res.returncode == 2, out
    assert "is unstable for N = 20 segments" in out and "Traceback" not in out
