"""Conversions between SI values and the contract's messages (contract.py): stamps, sensors, wrenches, named vectors."""
from __future__ import annotations

from collections.abc import Iterable, Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped, PoseStamped, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Path
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

NS_PER_S = 1_000_000_000
FRAME_VESSEL = "vessel"
FRAME_RISER = "riser"


def seconds_to_ns(t: float) -> int:
    """Simulation seconds to integer nanoseconds (stamps are exact multiples of the sample period)."""
    return int(round(t * NS_PER_S))


def stamp(ns: int) -> Time:
    return Time(sec=int(ns // NS_PER_S), nanosec=int(ns % NS_PER_S))


def stamp_ns(msg_stamp: Time) -> int:
    return int(msg_stamp.sec) * NS_PER_S + int(msg_stamp.nanosec)


def displacement_msg(p_tip: float, ns: int) -> PointStamped:
    msg = PointStamped()
    msg.header.stamp = stamp(ns)
    msg.header.frame_id = FRAME_VESSEL
    msg.point.x = float(p_tip)
    return msg


def slope_msg(slope: float, ns: int) -> Vector3Stamped:
    msg = Vector3Stamped()
    msg.header.stamp = stamp(ns)
    msg.header.frame_id = FRAME_VESSEL
    msg.vector.x = float(slope)
    return msg


def shear_msg(shear3: float, EI: float, ns: int) -> Vector3Stamped:
    """p'''(w) [1/m^2] in vector.x and the shear force EI p'''(w) [N] in vector.y."""
    msg = Vector3Stamped()
    msg.header.stamp = stamp(ns)
    msg.header.frame_id = FRAME_VESSEL
    msg.vector.x = float(shear3)
    msg.vector.y = float(EI * shear3)
    return msg


def wrench_msg(force_x: float, ns: int) -> WrenchStamped:
    """A horizontal force on the vessel [N] (command gamma or applied thrust tau)."""
    msg = WrenchStamped()
    msg.header.stamp = stamp(ns)
    msg.header.frame_id = FRAME_VESSEL
    msg.wrench.force.x = float(force_x)
    return msg


def set_wrench(msg: WrenchStamped, force_x: float, ns: int) -> WrenchStamped:
    """Refill a wrench message in place (the control loop reuses one message object per publisher)."""
    msg.header.stamp.sec = int(ns // NS_PER_S)
    msg.header.stamp.nanosec = int(ns % NS_PER_S)
    msg.wrench.force.x = float(force_x)
    return msg


def read_wrench(msg: WrenchStamped) -> tuple[int, float]:
    return stamp_ns(msg.header.stamp), float(msg.wrench.force.x)


def joint_state(fields: Sequence[str], values: Iterable[float], ns: int) -> JointState:
    """A stamped named vector (JointState is the common_interfaces type for that; Foxglove plots it)."""
    msg = JointState()
    msg.header.stamp = stamp(ns)
    msg.name = list(fields)
    msg.position = [float(v) for v in values]
    return msg


def read_joint_state(msg: JointState) -> dict[str, float]:
    return dict(zip(msg.name, msg.position))


def profile_msg(s: Sequence[float], p: Sequence[float], w: float, ns: int) -> Path:
    """p(s,t) as a path: x = p(s_i) [m], z = s_i - w [m] (0 at the vessel)."""
    msg = Path()
    msg.header.stamp = stamp(ns)
    msg.header.frame_id = FRAME_RISER
    for si, pi in zip(s, p):
        pose = PoseStamped()
        pose.header = msg.header
        pose.pose.position.x = float(pi)
        pose.pose.position.z = float(si - w)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def fill_profile(msg: Path, p: Sequence[float], ns: int) -> Path:
    """Refill a profile message made by profile_msg (same grid) in place with new p and stamp: ~20x cheaper
    than building one (the plant reuses one message per publisher)."""
    st = stamp(ns)
    msg.header.stamp = st
    for pose, pi in zip(msg.poses, p):
        pose.header.stamp = st
        pose.pose.position.x = float(pi)
    return msg


def read_profile(msg: Path) -> tuple[list[float], list[float]]:
    """(s - w, p) of a profile message."""
    return [ps.pose.position.z for ps in msg.poses], [ps.pose.position.x for ps in msg.poses]


def clock_msg(ns: int) -> Clock:
    return Clock(clock=stamp(ns))
