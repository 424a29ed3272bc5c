"""kb_recorder: records the suite's topics into a rosbag2 bag (MCAP) with rosbags.

Serialized messages are taken raw (no deserialization) and written as they come: in this thread,
or, with writer_process=True, handed to a child process that writes the bag (BagProcess). The
child suits a recorder spun in one thread with the nodes it records (kb_run --engine composed):
the loop waits for it and nothing is published meanwhile. A recorder in a process of its own
must not wait for it: on a busy machine it fell behind separate node processes by more than
their history and lost messages. Each message's
log time is its sim-time header stamp (read from the CDR bytes); a message without a stamp gets
the latest stamp seen. The bag's custom_data holds the parameters of every node and the run's
options, so that a bag is complete on its own.

In a run (`run_id` given) the recorder takes part in the lock-step (kb_common.lockstep): it
announces itself ready on /kb/ready once each of its subscriptions is matched, and publishes its
progress on /kb/recorded, which the plant waits for when the recorder falls behind.
"""
from __future__ import annotations

import threading
import time
from array import array
from collections import Counter, deque
from importlib import import_module

from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_parameter_events
from rclpy.serialization import deserialize_message, serialize_message

from kb_bringup.bag_process import BagProcess
from kb_bringup.bag_writer import InlineBag
from kb_common.cdr_decode import STAMPED_MIN, stamp_ns
from kb_common.lockstep import ProgressPublisher, Readiness, unmatched
from kb_common.qos import LOOP_QOS
from kb_common import topics
from kb_common.topics import CLOCK, loop_topics

# as these are published (rclpy's parameter events; diagnostics at depth 10); the loop: LOOP_QOS
QOS = {topics.PARAMETER_EVENTS: qos_profile_parameter_events, topics.DIAGNOSTICS: QoSProfile(depth=100)}
# Log time from the message's own sim-time stamp, except: no stamp (Float64MultiArray), or a stamp
# from the node's wall clock (ParameterEvent): those get the latest sim stamp seen.
STAMPED = {"std_msgs/msg/Float64MultiArray": False, "rcl_interfaces/msg/ParameterEvent": False}


def message_class(msgtype: str):
    package, _, name = msgtype.split("/")
    return getattr(import_module(f"{package}.msg"), name)


class Recorder(Node):
    """Writes every message of `topics`; counts them, and marks which of `periods` periods of
    `period_ns` each stamped topic covers (so that a run can check lock-step: no gap)."""

    def __init__(self, path: str, topics, custom_data: dict, periods: int = 0, period_ns: int = 1,
                 timing: bool = False, writer_process: bool = False, run_id: str | None = None):
        # the bag first (a writer process takes a moment to start): the plant starts the loop once
        # this node appears, and the subscriptions below follow at once
        self.bag = (BagProcess if writer_process else InlineBag)(path, topics, custom_data)
        try:
            super().__init__("kb_recorder")
        except Exception:
            self.bag.close()
            raise
        # topic -> stamp ns, wall ns at reception, ... in pairs (kb_bench); flat machine ints: nothing
        # for the garbage collector to scan, in the process that runs the loop
        self.arrivals = {} if timing else None
        self._lock = threading.Lock()
        self.counts = {}
        self.last_ns = {}
        self.periods, self.period_ns = periods, period_ns
        self._seen = {}
        self.covered = {}
        self.latest_ns = 0
        for topic, msgtype in topics:
            stamped = STAMPED.get(msgtype, True)
            self.counts[topic] = 0
            if stamped:
                self._seen[topic] = bytearray(periods)
                self.covered[topic] = 0
            self.create_subscription(message_class(msgtype), topic,
                                     lambda data, t=topic, s=stamped: self._write(t, s, data), QOS.get(topic, LOOP_QOS),
                                     raw=True)
        self.closed = False
        self._watchers = {}
        self._recent = {}  # topic -> its last (stamp, bytes), to drop re-sent copies
        self.copies = Counter()
        loop = {t for t, _ in loop_topics()}
        self._progress_topics = [t for t in self.covered if t in loop]
        self.readiness = self.progress = None
        if run_id is not None:
            self.readiness = Readiness(self, run_id, lambda: not self.unmatched())
            self.progress = ProgressPublisher(self)

    def unmatched(self) -> list[str]:
        """Recorded topics with no matched publisher yet."""
        return unmatched(self, self.counts)

    def newest_complete_ns(self) -> int:
        """The newest period received on every stamped loop topic (-1: none yet)."""
        return min((self.last_ns.get(t, -1) for t in self._progress_topics), default=-1)

    def watch(self, topic: str, msgtype: str, callback):
        """Also deliver topic's messages, deserialized, to callback (in the spin thread)."""
        self._watchers[topic] = (message_class(msgtype), callback)

    def note(self, topic: str, msg):
        """Write msg, a message of this process's own (kb_run's findings), at the latest stamp seen."""
        data = serialize_message(msg)
        with self._lock:
            if not self.closed:
                self.bag.write(topic, self.latest_ns, data)
                self.counts[topic] += 1

    def _write(self, topic: str, stamped: bool, data: bytes):
        watcher = self._watchers.get(topic)
        if watcher is not None:
            watcher[1](deserialize_message(data, watcher[0]))
        if stamped and len(data) < STAMPED_MIN:  # too short for a stamp (malformed): kept, as headerless
            stamped = False
        if stamped:
            ns = stamp_ns(data)
            if self._copy(topic, ns, data):
                return
            stamped = self._on_grid(ns)
        if stamped:
            self.latest_ns = max(self.latest_ns, ns)
            if self.arrivals is not None:
                self.arrivals.setdefault(topic, array("q")).extend((ns, time.monotonic_ns()))
        else:  # no stamp, or one off the run's periods (malformed, another publisher's): at the latest seen
            ns = self.latest_ns
        with self._lock:
            if self.closed:
                return
            self.bag.write(topic, ns, data)
            self.counts[topic] += 1
            if stamped or topic not in self.covered:  # an off-grid stamp is no period of the topic's
                self.last_ns[topic] = ns
            self._cover(topic, ns, stamped)
        if self.progress is not None:
            self.progress.taken(self.newest_complete_ns)
            if topic == CLOCK and stamped:  # the loop's first period (a malformed /clock is none)
                self.readiness.started()

    def _on_grid(self, ns: int) -> bool:
        """Whether ns is a period of the run (any stamp when the run's periods are not known). A
        stamp read from bytes that are not a message of the type, or far ahead of the run, must not
        become the run's progress (found: a garbage stamp froze kb_run's progress check)."""
        index, rest = divmod(ns, self.period_ns)
        return not self.periods or (rest == 0 and 0 <= index < self.periods)

    def _copy(self, topic: str, ns: int, data: bytes) -> bool:
        """Whether data is a copy of one of the topic's last messages (a re-send after a lost
        message, kb_common.lockstep): counted in `copies`, not written twice. A different message
        of the same stamp (another publisher) is written: the bag keeps what was on the wire."""
        recent = self._recent.setdefault(topic, deque(maxlen=4))
        if (ns, data) in recent:
            self.copies[topic] += 1
            return True
        recent.append((ns, data))
        return False

    def _cover(self, topic: str, ns: int, stamped: bool):
        index, rest = divmod(ns, self.period_ns)
        seen = self._seen.get(topic)
        if stamped and seen is not None and not rest and 0 <= index < self.periods and not seen[index]:
            seen[index] = 1
            self.covered[topic] += 1

    def close(self):
        """Close the bag (idempotent): metadata.yaml is written, the bag is readable. BagError if
        the writer process failed."""
        with self._lock:
            if not self.closed:
                self.closed = True
                self.bag.close()
