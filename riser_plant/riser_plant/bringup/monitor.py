"""riser-hil's own node: what it receives from the graph while a run goes on."""
from __future__ import annotations

import time

from riser_plant.assemble import Rows


class Monitor:
    """The launcher's own node: collects the monitoring topics into `Rows` (riser_plant.assemble).

    The plant starts once enough nodes subscribe to its state (hil.expected_monitors), so the state
    subscription is made last, by `arm`, once every other monitoring subscription is matched: then no row
    of the run can be missed.
    """

    def __init__(self, node) -> None:
        from nav_msgs.msg import Path as PathMsg
        from sensor_msgs.msg import JointState

        from riser_msgs_py import contract as c
        from riser_msgs_py import convert as cv
        from riser_msgs_py import wire

        self.node, self.c, self.cv, self.JointState = node, c, cv, JointState
        self.rows = Rows()
        self.gated = [node.create_subscription(JointState, c.CONTROLLER_STATE, self.on_ctrl, c.QOS_MONITOR),
                      wire.subscribe(node, PathMsg, c.PROFILE, self.on_profile, c.QOS_MONITOR),  # struct-decoded
                      node.create_subscription(JointState, c.PLANT_METRICS, self.on_metrics, c.QOS_LATCHED)]
        self.foreign_metrics = 0  # messages on the metrics topic that are not the plant's (on_metrics)
        self.faults: dict[str, float] = {}  # /riser/faults: fault name -> samples applied (latest report)
        node.create_subscription(JointState, c.FAULTS, self.on_faults, c.QOS_MONITOR)
        wire.subscribe(node, PathMsg, c.ESTIMATE_PROFILE, self.on_estimate, c.QOS_MONITOR)  # estimator: kalman
        self.armed = False
        from riser_msgs_py import diagnostics as dg

        self.dg = dg
        self.health: dict[str, dict] = {}  # node name -> its latest /diagnostics status (diagnostics.read_status)
        self.health_worst: dict[str, int] = {}  # node name -> the worst level it reported during the run
        self.lost: dict[str, float] = {}  # restartable node that exited -> simulated time [s] it was lost at
        node.create_subscription(self.dg_type(), dg.DIAGNOSTICS, self.on_diagnostics, dg.QOS_DIAGNOSTICS)
        self.first_row_wall: float | None = None  # time.monotonic() when the first plant state arrived
        self.spawned_wall: float | None = None  # when the nodes were started

    def arm(self) -> bool:
        """Subscribe to the plant state (which lets the plant start) once the other subscriptions match."""
        if not self.armed and all(sub.get_publisher_count() > 0 for sub in self.gated):
            self.node.create_subscription(self.JointState, self.c.PLANT_STATE, self.on_plant, self.c.QOS_MONITOR)
            self.armed = True
        return self.armed

    @staticmethod
    def dg_type():
        from diagnostic_msgs.msg import DiagnosticArray

        return DiagnosticArray

    def on_diagnostics(self, msg) -> None:
        for status in msg.status:
            st = self.dg.read_status(status)
            self.health[st["name"]] = st
            self.health_worst[st["name"]] = max(self.health_worst.get(st["name"], 0), st["level"])

    def on_plant(self, msg) -> None:
        if self.first_row_wall is None:
            self.first_row_wall = time.monotonic()
        self.rows.plant[self.cv.stamp_ns(msg.header.stamp)] = self.cv.read_joint_state(msg)

    def on_ctrl(self, msg) -> None:
        self.rows.controller[self.cv.stamp_ns(msg.header.stamp)] = self.cv.read_joint_state(msg)

    def on_profile(self, msg) -> None:
        self.rows.profiles[self.cv.stamp_ns(msg.header.stamp)] = self.cv.read_profile(msg)[1]

    def on_estimate(self, msg) -> None:
        self.rows.estimates[self.cv.stamp_ns(msg.header.stamp)] = self.cv.read_profile(msg)[1]

    def on_faults(self, msg) -> None:
        for name, count in zip(msg.name, msg.velocity):
            self.faults[name] = max(self.faults.get(name, 0.0), float(count))

    def on_metrics(self, msg) -> None:
        """The plant's metrics; a message on the topic without every field of monitoring.METRIC_FIELDS is not
        the plant's (another publisher in the run's ROS domain): warned about once, counted, never taken."""
        from riser_msgs_py.monitoring import METRIC_FIELDS

        m = self.cv.read_joint_state(msg)
        if missing := [f for f in METRIC_FIELDS if f not in m]:
            if not self.foreign_metrics:
                self.node.get_logger().warn(
                    f"{self.c.PLANT_METRICS}: ignored a message without {', '.join(missing)}: not the plant's "
                    f"metrics (another publisher in ROS domain {self.node.context.get_domain_id()}?)")
            self.foreign_metrics += 1
            return
        self.rows.add_metrics(m)

    @property
    def done(self) -> bool:
        m = self.rows.metrics
        return m is not None and m["done"] > 0 and self.cv.seconds_to_ns(m["t"]) in self.rows.plant
