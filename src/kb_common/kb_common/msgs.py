"""Conversions between numpy vectors and the geometry messages of the suite."""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped, WrenchStamped

from kb_common.stamps import set_stamp


def vec(v) -> np.ndarray:
    """geometry_msgs Vector3 or Point -> (3,) array."""
    return np.array((v.x, v.y, v.z))


def fill(dst, a):
    """Write a 3-vector into a Vector3 or Point in place."""
    dst.x, dst.y, dst.z = float(a[0]), float(a[1]), float(a[2])


def _stamped(msg_type, ns: int, frame_id: str):
    msg = msg_type()
    set_stamp(msg.header.stamp, ns)
    msg.header.frame_id = frame_id
    return msg


def pose(ns, frame_id, p, quat_xyzw=(0.0, 0.0, 0.0, 1.0)) -> PoseStamped:
    msg = _stamped(PoseStamped, ns, frame_id)
    fill(msg.pose.position, p)
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = (float(c) for c in quat_xyzw)
    return msg


def twist(ns, frame_id, linear, angular=(0.0, 0.0, 0.0)) -> TwistStamped:
    msg = _stamped(TwistStamped, ns, frame_id)
    fill(msg.twist.linear, linear)
    fill(msg.twist.angular, angular)
    return msg


def accel(ns, frame_id, linear, angular=(0.0, 0.0, 0.0)) -> AccelStamped:
    msg = _stamped(AccelStamped, ns, frame_id)
    fill(msg.accel.linear, linear)
    fill(msg.accel.angular, angular)
    return msg


def wrench(ns, frame_id, force, torque=(0.0, 0.0, 0.0)) -> WrenchStamped:
    msg = _stamped(WrenchStamped, ns, frame_id)
    fill(msg.wrench.force, force)
    fill(msg.wrench.torque, torque)
    return msg
