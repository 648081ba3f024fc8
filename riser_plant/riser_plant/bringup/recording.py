"""Start and stop the `recorder` node as a separate process (used by `riser-hil --record BAG`).

The recorder runs in its own process so that writing the bag never competes with the launcher's own
monitoring for the GIL. start_recorder returns once the recorder has matched every topic's publisher (it
prints `recorder: ready`), or after a bounded wait; stop() asks it to finish (SIGINT: it drains what is in
flight and closes the bag) and kills it only if it does not end within the grace period.
"""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Optional
from collections.abc import Sequence

from riser_plant.bringup.child_process import dies_with_parent
from riser_plant.rosbag2 import BagError

READY = "recorder: ready"


class Recorder:
    """A running recorder process; only this process is ever signalled."""

    def __init__(self, proc: subprocess.Popen, log: Path, bag: Path) -> None:
        self.proc, self.log, self.bag = proc, log, bag

    def wait_ready(self, timeout: float) -> bool:
        """True once the recorder announced it is ready; False if it died or the wait ran out."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if READY in self.log.read_text(errors="replace"):
                return True
            if self.proc.poll() is not None:
                return False
            time.sleep(0.05)
        return False

    def stop(self, grace: float = 10.0) -> int:
        """SIGINT, wait up to `grace` s for the bag to be closed, then SIGKILL; returns the exit status."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            return self.proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait(timeout=5)


def ros_list(values: Sequence[str]) -> str:
    """A list of strings as the value of a `-p name:=value` ROS argument."""
    return "[" + ", ".join(repr(v) for v in values) + "]"


def recorder_command(bag: Path, topics: Sequence[str] = (), exclude: Sequence[str] = (),
                     params_file: Optional[Path] = None, expect_reports: Sequence[str] = ()) -> list[str]:
    """The command line of a recorder process."""
    cmd = [sys.executable, "-m", "riser_plant.bagtools.recorder_node", "--ros-args", "-p", f"bag:={bag}"]
    if topics:
        cmd += ["-p", f"topics:={ros_list(topics)}"]
    if exclude:
        cmd += ["-p", f"exclude:={ros_list(exclude)}"]
    if params_file is not None:
        cmd += ["-p", f"params_file:={params_file}"]
    if expect_reports:
        cmd += ["-p", f"expect_reports:={ros_list(expect_reports)}"]
    return cmd


def start_recorder(bag_path: Path, log_dir: Path, env: dict, topics: Sequence[str] = (),
                   exclude: Sequence[str] = (), params_file: Optional[Path] = None,
                   ready_timeout: float = 30.0, expect_reports: Sequence[str] = ()) -> Recorder:
    """Start a recorder writing `bag_path` (its log in log_dir/recorder.log) and wait until it is ready;
    `expect_reports`: the nodes whose /diagnostics report the bag must hold before the recorder's drain ends.

    params_file defaults to riser-hil's layout: the params.yaml next to log_dir, if there is one; it is
    stored in the bag as riser_params.yaml. Raises BagError if the bag exists or the recorder fails to start."""
    bag_path = Path(bag_path).resolve()
    if bag_path.exists():
        raise BagError(f"{bag_path} exists already; a bag is never overwritten: choose a new path")
    if params_file is None and (Path(log_dir).parent / "params.yaml").is_file():
        params_file = Path(log_dir).parent / "params.yaml"
    log = Path(log_dir) / "recorder.log"
    with open(log, "w") as fh:
        proc = subprocess.Popen(recorder_command(bag_path, topics, exclude, params_file, expect_reports), stdout=fh,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
                                preexec_fn=dies_with_parent())
    recorder = Recorder(proc, log, bag_path)
    if not recorder.wait_ready(ready_timeout):
        recorder.stop()
        lines = log.read_text(errors="replace").strip().splitlines()
        raise BagError(f"the recorder did not start: {lines[-1] if lines else 'no output'} (see {log})")
    return recorder
