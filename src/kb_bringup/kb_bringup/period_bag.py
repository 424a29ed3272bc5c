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
WRENCHES = (("/tissue/contact_wrench", "force"), ("/force_sensor/wrench_raw", "measured"),
            ("/force_sensor/wrench_filtered", "f_hat"), ("/force_sensor/wrench_rate", "f_hat_dot"))
REFERENCES = ("/force_reference", "/force_reference/rate", "/force_reference/accel")


def period_messages(ns: int, row: bytes, frame: str, joint_names):
    """(topic, ns, serialized message) of the period stamped ns, from its row (float64 bytes)."""
    *parts, joints = np.split(np.frombuffer(row), _SPLITS)
    r = dict(zip((name for name, _ in ROW), parts))
    q, v = np.split(joints, 2)
    yield "/clock", ns, msgs.clock(ns)
    yield "/d2m2/joint_states", ns, msgs.joint_state(ns, frame, joint_names, q, v)
    yield "/d2m2/ee_pose", ns, msgs.pose(ns, frame, r["tool_p"], r["tool_quat"])
    yield "/d2m2/ee_twist", ns, msgs.twist(ns, frame, r["tool_v"], r["tool_omega"])
    yield "/tissue/pose", ns, msgs.pose(ns, frame, r["tissue_p"])
    yield "/tissue/twist", ns, msgs.twist(ns, frame, r["tissue_v"])
    yield "/tissue/accel", ns, msgs.accel(ns, frame, r["tissue_a"])
    yield topics.TRACKER_POSE, ns, msgs.pose(ns, frame, r["tracked_p"])
    yield topics.TRACKER_TWIST, ns, msgs.twist(ns, frame, r["tracked_v"])
    yield topics.TRACKER_ACCEL, ns, msgs.accel(ns, frame, r["tracked_a"])
    for topic, part in WRENCHES:
        yield topic, ns, msgs.wrench(ns, frame, r[part])
    for topic, value in zip(REFERENCES, r["reference"]):
        yield topic, ns, msgs.wrench(ns, frame, (0.0, 0.0, float(value)))
    yield "/d2m2/wrench_command", ns, msgs.wrench(ns, frame, r["wrench"][:3], r["wrench"][3:])
    u = r["u_task"]
    yield "/adaptive_force_controller/control_input", ns, msgs.accel(ns, frame, u[:3], (u[3], u[4], 0.0))
    yield "/adaptive_force_controller/parameter_estimates", ns, msgs.float64_array(r["theta_hat"])
