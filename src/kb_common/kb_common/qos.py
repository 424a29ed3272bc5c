"""Quality of service of the lock-step loop.

Reliable, so that no period's message is dropped; transient-local with a deep history, so that a
subscriber matched a little late (discovery at start-up) still receives what was published
before it matched; the recorder reads with the same profile.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

LOOP_DEPTH = 1000

LOOP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=LOOP_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

# What a real-time input keeps: the newest message only. A node that has fallen behind the wall
# clock then handles the newest period, not a queue of old ones (each handled late, in order).
REALTIME_INPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


def input_qos(realtime: bool) -> QoSProfile:
    """The QoS of a loop input: LOOP_QOS in lock-step, REALTIME_INPUT_QOS in real time."""
    return REALTIME_INPUT_QOS if realtime else LOOP_QOS
