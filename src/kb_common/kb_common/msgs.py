"""The suite's loop messages on the wire: pre-serialized publish, raw take (kb_common.cdr).

Publishers of the loop publish the bytes of `pose`, `twist`, `accel`, `wrench`, `joint_state`,
`clock` and `float64_array` (Publisher.publish accepts serialized bytes); `subscribe` takes raw
bytes and hands the callback a decoded message with the attribute structure of the rclpy one.
A message that does not decode (malformed bytes from another publisher) is counted in `rejected`
under its topic, never passed on.
"""
from __future__ import annotations

from collections import Counter

import numpy as np

from kb_common.cdr import CdrError, accel, clock, float64_array, joint_state, pose, twist, wrench  # noqa: F401
from kb_common.cdr_decode import decoder


def vec(v) -> np.ndarray:
    """geometry_msgs Vector3 or Point -> (3,) array."""
    return np.array((v.x, v.y, v.z))


def msgtype(msg_class) -> str:
    """rclpy message class -> its rosbags-style name, e.g. geometry_msgs/msg/WrenchStamped."""
    return f"{msg_class.__module__.split('.')[0]}/msg/{msg_class.__name__}"


def subscribe(node, msg_class, topic: str, callback, qos, rejected: Counter):
    """A raw subscription of node on topic whose callback gets the decoded message."""
    decode = decoder(msgtype(msg_class))

    def on_data(data: bytes):
        try:
            msg = decode(data)
        except CdrError:
            rejected[f"{topic}: malformed message"] += 1
            return
        callback(msg)
    return node.create_subscription(msg_class, topic, on_data, qos, raw=True)
