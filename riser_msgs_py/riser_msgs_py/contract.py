"""The interface contract of the vessel-riser digital twin: every topic, its type, QoS, fields and units.

Only common_interfaces message types are used (no custom .msg), so any ROS 2 Jazzy install, Foxglove and
`ros2 bag` can read every topic. All values are SI. Every stamp is the *plant's simulation time* of the
sensor sample a message belongs to (builtin_interfaces/Time, exact nanoseconds t = k * sample_period).

Control loop, one sample k (t_k = k * sample_period):

    plant --sensors(t_k)--> controller --command(t_k)--> actuator --thrust(t_k)--> plant

The actuator seam. A real thruster driver replaces `backlash_actuator` by implementing exactly this:
  * subscribe COMMAND (geometry_msgs/WrenchStamped, QOS_COMMAND_IN): wrench.force.x = gamma, the commanded
    horizontal thrust on the vessel [N], positive in +p; header.stamp = the sensor sample it answers;
    header.frame_id = "<sender>#<link>.<freshness>.<tag>": the sending node's name and the command's
    signature (riser_msgs_py.command_auth). Apply only a command whose tag verifies with hil.command_key and
    whose freshness value is newer than the newest accepted on its link and than the driver's activation
    (command_auth.Verifier); refuse every other one without applying or answering it, whoever claims to
    have sent it. Publishers other than hil.command_source are reported on /diagnostics (ERROR), not obeyed
    or held for (riser_plant's IntruderDetector).
  * publish THRUST (geometry_msgs/WrenchStamped, QOS_CONTROL): wrench.force.x = tau, the thrust actually
    delivered [N] (measured or estimated by the driver); header.stamp = the stamp of the command it applies
    (or, from the watchdog, the driver's current time, but never at or before the newest command applied:
    at least 1 ns after it, since a driver's clock may lag the plant's and the plant orders THRUST by stamp);
    header.frame_id = "vessel". All other fields 0.
  * publish one THRUST per COMMAND received, as soon as possible. In lockstep the plant waits for it.
  * in realtime (hil.mode; a graph with hardware in it is always realtime), if no COMMAND arrives within its
    watchdog timeout: command zero thrust, publish THRUST with
    force.x = 0 and warn. Re-sent commands (same stamp) are answered again without being re-applied; older
    stamps too.
  * a NaN/inf gamma is refused: not applied, answered with the thrust in force (so a lockstep plant is not
    left waiting), its stamp not consumed (a finite command with that stamp is still applied), not counted
    as a command by the watchdog, and counted on /diagnostics as the value `commands_refused`.
  * a lifecycle node: THRUST only while active; deactivate and shutdown stop the thruster; a driver that
    loses its hardware goes through on_error (zero thrust) to unconfigured.
Nothing else in the graph changes when the driver is swapped. The executable definition of this contract is
the conformance suite tests/conformance (run it against any driver: docs/driver_conformance.md);
riser_plant/drivers/seam.py implements it once for this project's drivers.
"""
from __future__ import annotations

from dataclasses import dataclass

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from riser_msgs_py.diagnostics import DIAGNOSTICS, DIAGNOSTICS_TYPE, QOS_DIAGNOSTICS

NAMESPACE = "/riser"

# ---- control loop (every sample) ----
SENSOR_DISPLACEMENT = "/riser/sensors/displacement"  # geometry_msgs/PointStamped: point.x = p(w,t) [m]
SENSOR_SLOPE = "/riser/sensors/slope"  # geometry_msgs/Vector3Stamped: vector.x = p'(w,t) = dp/ds at s = w [-]
SENSOR_SHEAR = "/riser/sensors/shear"  # geometry_msgs/Vector3Stamped: vector.x = p'''(w,t) = d3p/ds3 [1/m^2],
#                                        vector.y = EI p'''(w,t), the shear force the gauge reads [N]
COMMAND = "/riser/command"  # geometry_msgs/WrenchStamped: wrench.force.x = gamma, commanded thrust [N]
THRUST = "/riser/thrust"  # geometry_msgs/WrenchStamped: wrench.force.x = tau, applied thrust [N]
CLOCK = "/clock"  # rosgraph_msgs/Clock: the plant's simulation time

# ---- monitoring (output period, default 0.05 s) ----
PROFILE = "/riser/profile"  # nav_msgs/Path, frame "riser": pose i position x = p(s_i,t) [m], z = s_i - w [m]
#                             (z = 0 at the vessel, -w at the sea bed), orientation identity
ESTIMATE_PROFILE = "/riser/estimate/profile"  # nav_msgs/Path like PROFILE: the profile the controller's Kalman
#                                               estimator reconstructs from the boundary sensors (estimator: kalman)
# The three JointState topics carry a named vector (name = the fields, position = the values); their fields
# and units are the core's names tables, listed in monitoring.py (which needs riser_core; this module does not).
PLANT_STATE = "/riser/plant/state"  # sensor_msgs/JointState: monitoring.PLANT_STATE_FIELDS
CONTROLLER_STATE = "/riser/controller/state"  # sensor_msgs/JointState: monitoring.CONTROLLER_STATE_FIELDS
PLANT_METRICS = "/riser/plant/metrics"  # sensor_msgs/JointState: monitoring.METRIC_FIELDS (at every output period
#                                         and at the end of a run; the newest is latched: QOS_LATCHED)
FAULTS = "/riser/faults"  # sensor_msgs/JointState, published by plant (sensor faults) and backlash_actuator (thruster
#                           faults) at start, at every fault's onset and end, and at the end of the run: name = each
#                           fault of the faults file ("f<i>: <target> <type> ..."), position = 1 active / 0 not,
#                           velocity = samples it was applied to so far; header.stamp = the sample of the change

# A monitor (riser-hil, a recorder; the plant waits for hil.expected_monitors of them before sample 0)
# subscribes to every one of these.
MONITOR_TOPICS = (PLANT_STATE, PROFILE, PLANT_METRICS, CONTROLLER_STATE)
SENSOR_TOPICS = (SENSOR_DISPLACEMENT, SENSOR_SLOPE, SENSOR_SHEAR)
RISER_TOPICS = (SENSOR_DISPLACEMENT, SENSOR_SLOPE, SENSOR_SHEAR, COMMAND, THRUST, PROFILE, PLANT_STATE,
                CONTROLLER_STATE, PLANT_METRICS, FAULTS, ESTIMATE_PROFILE)

UNITS = {  # the control loop's topics; the monitoring topics' fields and units: monitoring.py
    SENSOR_DISPLACEMENT: "point.x: m",
    SENSOR_SLOPE: "vector.x: 1 (dp/ds)",
    SENSOR_SHEAR: "vector.x: 1/m^2 (d3p/ds3); vector.y: N (EI d3p/ds3)",
    COMMAND: "wrench.force.x: N",
    THRUST: "wrench.force.x: N",
    CLOCK: "s",
    PROFILE: "poses[i].pose.position.x: m; .z: m (s - w)",
    ESTIMATE_PROFILE: "poses[i].pose.position.x: m; .z: m (s - w)",
    FAULTS: "name: the fault; position: 1 (active) or 0; velocity: samples applied (1)",
}

# Where the command's tag and freshness travel, and why (command_auth): in header.frame_id of the standard
# WrenchStamped, after the sender's name, so every tool (bags, Foxglove, ros2 topic echo, a third-party driver)
# reads the command unchanged and the 64-bit freshness value and 48-bit tag are exact text.
#
# Control-loop topics: reliable (lockstep must not lose a sample), and transient-local with 1000 samples
# (1 s at 1 kHz) of history, so that a recorder whose subscription is matched a little late (DDS discovery is
# not symmetric) still gets every sample from the first. A late joiner's old samples are harmless in the
# loop: controller and actuator answer stamps they have passed without applying them, the plant ignores them.
QOS_CONTROL = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The driver's COMMAND subscription: volatile, so a driver that (re)starts mid-run is handed no history (DDS
# sends a writer's kept samples only to transient-local readers); the controller still publishes with
# QOS_CONTROL (a late recorder gets every command; a transient-local writer matches a volatile reader). This
# is the first of two freshness rules; the second does not depend on QoS: command_auth.Verifier refuses every
# command signed before the driver's activation, and every one not newer than the last accepted (a replayed
# bag, a re-sent old message). The window is the driver's own activation on the signer's wall clock (not the
# plant's simulation clock), because simulation time starts again at 0 in every run: a command recorded in
# an earlier run would be "fresh" against a plant clock, never against the wall clock.
QOS_COMMAND_IN = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.VOLATILE)
# Monitoring topics: reliable, and transient-local with 10 s of history (200 rows at 20 Hz), so a monitor
# whose subscription is matched late (DDS discovery is not symmetric) still receives the first rows.
QOS_MONITOR = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
# A subscriber that wants only the newest metrics (the final ones, once a run has ended) reads with this:
# transient-local, so a late one still gets them from the publisher's history, and depth 1, so it gets only the
# newest. The metrics' publisher offers QOS_MONITOR (TOPICS): with a history of 1, a reliable reader that fell
# behind (a recorder on a loaded machine whose shared-memory port queue overflowed) could not be repaired and
# lost metrics (a suite run: 19 of 21 in a composed run's bag).
QOS_LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
# /clock: reliable, volatile (a node that starts late takes the time from the next message, not a backlog), and
# 1000 samples of history like the control topics: a reliable reader that falls behind (a recorder on a
# loaded machine, while a lockstep 1 kHz run publishes several thousand a second) is repaired from that
# history once the shared-memory queue of its port (about 500 messages) has overflowed; with 10, such a
# recorder's bag lost /clock samples.
QOS_CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)


@dataclass(frozen=True)
class TopicSpec:
    name: str
    type_name: str  # ROS 2 type, e.g. geometry_msgs/msg/WrenchStamped
    qos: QoSProfile


TOPICS = {
    SENSOR_DISPLACEMENT: TopicSpec(SENSOR_DISPLACEMENT, "geometry_msgs/msg/PointStamped", QOS_CONTROL),
    SENSOR_SLOPE: TopicSpec(SENSOR_SLOPE, "geometry_msgs/msg/Vector3Stamped", QOS_CONTROL),
    SENSOR_SHEAR: TopicSpec(SENSOR_SHEAR, "geometry_msgs/msg/Vector3Stamped", QOS_CONTROL),
    COMMAND: TopicSpec(COMMAND, "geometry_msgs/msg/WrenchStamped", QOS_CONTROL),
    THRUST: TopicSpec(THRUST, "geometry_msgs/msg/WrenchStamped", QOS_CONTROL),
    CLOCK: TopicSpec(CLOCK, "rosgraph_msgs/msg/Clock", QOS_CLOCK),
    PROFILE: TopicSpec(PROFILE, "nav_msgs/msg/Path", QOS_MONITOR),
    ESTIMATE_PROFILE: TopicSpec(ESTIMATE_PROFILE, "nav_msgs/msg/Path", QOS_MONITOR),
    PLANT_STATE: TopicSpec(PLANT_STATE, "sensor_msgs/msg/JointState", QOS_MONITOR),
    CONTROLLER_STATE: TopicSpec(CONTROLLER_STATE, "sensor_msgs/msg/JointState", QOS_MONITOR),
    PLANT_METRICS: TopicSpec(PLANT_METRICS, "sensor_msgs/msg/JointState", QOS_MONITOR),
    FAULTS: TopicSpec(FAULTS, "sensor_msgs/msg/JointState", QOS_MONITOR),
    # node health, 1 Hz wall time per node (riser_msgs_py.diagnostics; the ROS convention's topic)
    DIAGNOSTICS: TopicSpec(DIAGNOSTICS, DIAGNOSTICS_TYPE, QOS_DIAGNOSTICS),
}
