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
