"""The lock-step loop's start and flow control, shared by the nodes and the recorder.

Start. A node of the loop is ready once every loop subscription it has is matched with a
publisher, counted from the subscriber side (DDS matching, not the graph's cache, which still
lists the nodes of a run that is ending) and, for a managed node, once it is active. While ready
and not yet started, it announces itself ten times a second on /kb/ready
(diagnostic_msgs/KeyValue: key = node name, value = its run_id). The plant starts the loop when
every node of its `wait_for_nodes` has announced itself with the plant's own run_id: a node of
an earlier run in the same domain never counts, and nothing is published before every loop
subscription can receive it (the loop's QoS is transient-local, so a message published after a
reader matched but before the writer saw it is still delivered).

Recovery. Reliable DDS repairs a lost sample only at its writer's next heartbeat (seconds on a
loaded machine: a stall seen by kb_run). A node of the loop that has waited RESEND_S for the
inputs of the period it is at asks for them again on /kb/resend (std_msgs/Header: stamp = that
period, frame_id = the node); every node whose last published period is that one publishes its
outputs for it again, the same bytes. Receivers take the first message of a stamp and drop the
copies (Inbox: counted as duplicates, not as rejected; the recorder: an identical copy is not
written twice).

Flow. The recorder publishes on /kb/recorded (std_msgs/Header: stamp = the newest period it has
received on every stamped loop topic, frame_id = run_id). With `record_window` W > 0 the plant
does not publish period t before the recorder has reached t - W periods: a slow recorder slows
the loop instead of falling more than LOOP_DEPTH messages behind a publisher, where reliable
KEEP_LAST DDS would drop what it had not taken.
"""
from __future__ import annotations

import time
from typing import Callable

from diagnostic_msgs.msg import KeyValue
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header

from kb_common.stamps import set_stamp, to_ns
from kb_common.topics import READY, RECORDED, RESEND, loop_topics

ANNOUNCE_S = 0.1  # s wall between two announcements of a ready node
RESEND_S = 0.5  # s wall a node waits for its period's inputs before it asks for them again
FIRST_PERIOD_TIMEOUT = 30.0  # s wall the plant waits for the first period's inputs (a starved machine)
CONTROL_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
_LOOP = frozenset(t for t, _ in loop_topics())


def unmatched(node, topics=None) -> list[str]:
    """node's subscriptions (on `topics`, default the loop topics) with no matched publisher."""
    wanted = _LOOP if topics is None else frozenset(topics)
    return sorted(s.topic_name for s in node.subscriptions
                  if s.topic_name in wanted and s.get_publisher_count() == 0)


class Readiness:
    """Announces node on /kb/ready while `ready()` holds, until `started()` (its first period)."""

    def __init__(self, node, run_id: str, ready: Callable[[], bool]):
        self._node, self._run_id, self._ready = node, run_id, ready
        self._pub = node.create_publisher(KeyValue, READY, CONTROL_QOS)
        self._timer = node.create_timer(ANNOUNCE_S, self._announce)

    def _announce(self):
        if self._ready():
            self._pub.publish(KeyValue(key=self._node.get_name(), value=self._run_id))

    def started(self):
        """The node handled its first period: no more announcements (idempotent)."""
        if self._timer is not None:  # cancelled, not destroyed: a spin loop may hold its handle (kb_common.lean)
            self._timer.cancel()
            self._timer = None


class ReadyNodes:
    """Which of `wanted` have announced themselves on /kb/ready with run_id."""

    def __init__(self, node, run_id: str, wanted, on_change: Callable[[], None] = lambda: None):
        self.run_id, self.wanted, self.seen = run_id, frozenset(wanted), set()
        self._on_change = on_change
        node.create_subscription(KeyValue, READY, self._on_ready, CONTROL_QOS)

    def _on_ready(self, msg: KeyValue):
        if msg.value == self.run_id and msg.key in self.wanted and msg.key not in self.seen:
            self.seen.add(msg.key)
            self._on_change()

    def missing(self) -> list[str]:
        return sorted(self.wanted - self.seen)


class RecorderProgress:
    """Plant side of the flow control: `allows(t_ns)` once the recorder is within the window."""

    def __init__(self, node, run_id: str, window_periods: int, period_ns: int, on_progress: Callable[[], None]):
        self.window_ns = window_periods * period_ns
        self.recorded_ns = -period_ns  # nothing recorded yet: period 0 is within any window
        self._run_id, self._on_progress = run_id, on_progress
        if window_periods:
            node.create_subscription(Header, RECORDED, self._on_recorded, CONTROL_QOS)

    def _on_recorded(self, msg: Header):
        ns = to_ns(msg.stamp)
        if msg.frame_id == self._run_id and ns > self.recorded_ns:
            self.recorded_ns = ns
            self._on_progress()

    def allows(self, t_ns: int) -> bool:
        return not self.window_ns or t_ns - self.recorded_ns <= self.window_ns


class ProgressPublisher:
    """Recorder side of the flow control: publishes its progress every EVERY messages taken."""

    EVERY = 200  # messages (about 12 periods of the loop's 17 topics)

    def __init__(self, node, run_id: str):
        self._pub = node.create_publisher(Header, RECORDED, CONTROL_QOS)
        self._run_id, self._count, self._sent = run_id, 0, -1

    def taken(self, newest_complete_ns: Callable[[], int]):
        self._count += 1
        if self._count % self.EVERY:
            return
        ns = newest_complete_ns()
        if ns > self._sent:
            self._sent = ns
            msg = Header(frame_id=self._run_id)
            set_stamp(msg.stamp, ns)
            self._pub.publish(msg)


class Resender:
    """A node's side of the recovery: `publish(ns, outputs)` publishes a period's outputs and keeps
    them; a request for that period publishes them again. `done()` once per period handled;
    `waiting_for()` gives the stamp the node waits for (None: nothing to ask for)."""

    def __init__(self, node, waiting_for: Callable[[], int | None], enabled: bool = True):
        self._node, self._waiting_for = node, waiting_for
        self._last = (None, ())  # (stamp, ((publisher, bytes), ...)) of the last period published
        self._progress = time.monotonic()
        self.requested = self.resent = 0  # for /diagnostics
        if enabled:  # in real time periods are skipped, never waited for
            self._pub = node.create_publisher(Header, RESEND, CONTROL_QOS)
            node.create_subscription(Header, RESEND, lambda msg: self._resend(to_ns(msg.stamp)), CONTROL_QOS)
            node.create_timer(RESEND_S, self._check)

    def publish(self, ns: int, outputs):
        outputs = tuple(outputs)
        for pub, data in outputs:
            pub.publish(data)
        self._last = (ns, outputs)

    def done(self):
        self._progress = time.monotonic()

    def _check(self):
        ns = self._waiting_for()
        if ns is None or time.monotonic() - self._progress < RESEND_S:
            return
        msg = Header(frame_id=self._node.get_name())
        set_stamp(msg.stamp, ns)
        self._pub.publish(msg)
        self.requested += 1
        self._resend(ns)  # its own outputs too: what the others wait for may be lost on the way out
        self._progress = time.monotonic()

    def _resend(self, ns: int):
        last_ns, outputs = self._last
        if ns == last_ns:
            for pub, data in outputs:
                pub.publish(data)
            self.resent += 1
