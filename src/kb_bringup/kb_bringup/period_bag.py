"""One period of the in-process engine as a row of numbers, and the messages the nodes would
publish for it: the bag writer process (BagProcess expand) encodes them off the loop's core.
Imports only numpy and kb_common.msgs, so that the writer process starts quickly.
"""
from __future__ import annotations

import numpy as np

from kb_common import msgs, topics

# Name and length of each part of a row, in order; the joint positions and velocities follow.
ROW = (("tool_p", 3), ("tool_quat", 4), ("tool_v", 3), ("tool_omega", 3), ("tissue_p", 3), ("tissue_v", 3),
       ("tissue_a", 3), ("tracked_p", 3), ("tracked_v", 3), ("tracked_a", 3), ("force", 3), ("measured", 3), ("f_hat", 3), ("f_hat_dot", 3), ("reference", 3),
       ("wrench", 6), ("u_task", 5), ("theta_hat", 3))
_SPLITS = np.cumsum([n for _, n in ROW])
WRENCHES = ((topics.CONTACT_WRENCH, "force"), (topics.WRENCH_RAW, "measured"),
            (topics.WRENCH_FILTERED, "f_hat"), (topics.WRENCH_RATE, "f_hat_dot"))
REFERENCES = (topics.REFERENCE, topics.REFERENCE_RATE, topics.REFERENCE_ACCEL)


def period_messages(ns: int, row: bytes, frame: str, joint_names):
    """(topic, ns, serialized message) of the period stamped ns, from its row (float64 bytes)."""
    *parts, joints = np.split(np.frombuffer(row), _SPLITS)
    r = dict(zip((name for name, _ in ROW), parts))
    q, v = np.split(joints, 2)
    yield topics.CLOCK, ns, msgs.clock(ns)
    yield topics.JOINT_STATES, ns, msgs.joint_state(ns, frame, joint_names, q, v)
    yield topics.EE_POSE, ns, msgs.pose(ns, frame, r["tool_p"], r["tool_quat"])
    yield topics.EE_TWIST, ns, msgs.twist(ns, frame, r["tool_v"], r["tool_omega"])
    yield topics.TISSUE_POSE, ns, msgs.pose(ns, frame, r["tissue_p"])
    yield topics.TISSUE_TWIST, ns, msgs.twist(ns, frame, r["tissue_v"])
    yield topics.TISSUE_ACCEL, ns, msgs.accel(ns, frame, r["tissue_a"])
    yield topics.TRACKER_POSE, ns, msgs.pose(ns, frame, r["tracked_p"])
    yield topics.TRACKER_TWIST, ns, msgs.twist(ns, frame, r["tracked_v"])
    yield topics.TRACKER_ACCEL, ns, msgs.accel(ns, frame, r["tracked_a"])
    for topic, part in WRENCHES:
        yield topic, ns, msgs.wrench(ns, frame, r[part])
    for topic, value in zip(REFERENCES, r["reference"]):
        yield topic, ns, msgs.wrench(ns, frame, (0.0, 0.0, float(value)))
    yield topics.WRENCH_COMMAND, ns, msgs.wrench(ns, frame, r["wrench"][:3], r["wrench"][3:])
    u = r["u_task"]
    yield topics.CONTROL_INPUT, ns, msgs.accel(ns, frame, u[:3], (u[3], u[4], 0.0))
    yield topics.PARAMETER_ESTIMATES, ns, msgs.float64_array(r["theta_hat"])
