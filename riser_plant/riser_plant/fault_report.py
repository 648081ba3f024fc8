"""Faults of a node on /riser/faults and in its log: what was injected, when it started and ended.

The plant (sensor faults) and backlash_actuator (thruster faults) each own one `FaultReporter` for their part of
the faults file (riser_core.faults). It publishes the node's faults once at start (all inactive; a node with no
faults publishes an empty list, so a recorder always finds the topic's publishers), again at each sample where
the set of active faults changes (one log line per onset and end), at the run's last sample (`last_k`, from
hil.duration) and at `final()`. Message layout:
contract.FAULTS.
"""
from __future__ import annotations

from sensor_msgs.msg import JointState

from riser_core.faults import Faults
from riser_msgs_py import contract as c
from riser_msgs_py import convert as cv


class FaultReporter:
    """Publishes and logs the transitions of `faults` on `targets` (sensor or thruster faults) of one node."""

    def __init__(self, node, faults: Faults, targets: tuple[str, ...], last_k: int = -1) -> None:
        self.node, self.faults, self.targets, self.last_k = node, faults, targets, last_k
        self.index = [i for i, f in enumerate(faults.faults) if f["target"] in targets]
        self.names = faults.labels(targets)
        self.active: set[int] = set()
        self.pub = node.create_publisher(JointState, c.FAULTS, c.QOS_MONITOR)
        self.publish(0)
        if self.index:
            node.get_logger().info(f"faults file {faults.source}: {'; '.join(self.names)}")

    def __bool__(self) -> bool:
        return bool(self.index)

    def publish(self, ns: int) -> None:
        count = self.faults.arrays.applied
        msg = cv.joint_state(self.names, [1.0 if i in self.active else 0.0 for i in self.index], ns)
        msg.velocity = [float(count[i]) for i in self.index]
        self.pub.publish(msg)

    def update(self, k: int, ns: int) -> None:
        """Call after the faults of sample k (stamp ns) were applied: log and publish what changed."""
        now = set(self.faults.active(k, self.targets))
        if now == self.active:
            if k == self.last_k:  # the run's last sample (hil.duration): the final counts
                self.publish(ns)
            return
        log = self.node.get_logger()
        for i in sorted(now - self.active):
            log.warn(f"fault f{i + 1} active from t = {ns / 1e9:g} s: {self.faults.faults[i]['target']} "
                     f"{self.faults.faults[i]['type']}")
        for i in sorted(self.active - now):
            log.info(f"fault f{i + 1} ended at t = {ns / 1e9:g} s ({int(self.faults.arrays.applied[i])} samples)")
        self.active = now
        self.publish(ns)
        diag = getattr(self.node, "diag", None)  # riser_msgs_py.diagnostics.Diagnostics, where the node has one
        if diag is not None:
            diag.set("faults_active", ", ".join(f"f{i + 1}" for i in sorted(now)) or "none")
            if now:
                diag.hold("faults", 1, f"{len(now)} fault(s) injected")  # WARN while a fault is active
            else:
                diag.release("faults")

    def final(self, ns: int) -> None:
        """At the end of a run: the final counts."""
        self.publish(ns)
