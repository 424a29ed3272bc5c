"""The lock-step loop's start and flow control, shared by the nodes and the recorder.

Authentication. Every message of the three control topics carries a token: an HMAC of its
content under the run's secret, which kb_run draws for each run and hands to its nodes in the
environment (KB_RUN_SECRET), never as a parameter. A message whose token does not match is dropped
and counted (`forged`): a participant that does not hold the secret cannot announce a node ready,
ask for re-sends or move the recorder's progress. Without the variable (a node started alone)
the key is empty, and the tokens only tell runs apart.

Start. A node of the loop is ready once every loop subscription it has is matched with a
publisher, counted from the subscriber side (DDS matching, not the graph's cache, which still
lists the nodes of a run that is ending) and, for a managed node, once it is active. While ready
and not yet started, it announces itself ten times a second on /kb/ready
(diagnostic_msgs/KeyValue: key = node name, value = the token of its name and run_id). The plant
starts the loop when every node of its `wait_for_nodes` has announced itself with the token of
the plant's own run_id: a node of an earlier run in the same domain never counts, and nothing is published before every loop
subscription can receive it (the loop's QoS is transient-local, so a message published after a
reader matched but before the writer saw it is still delivered).

Recovery. Reliable DDS repairs a lost sample only at its writer's next heartbeat (seconds on a
loaded machine: a stall seen by kb_run). A node of the loop that has waited RESEND_S for the
inputs of the period it is at asks for them again on /kb/resend (std_msgs/Header: stamp = that
period, frame_id = the node and its token); every node whose last published period is that one
publishes its outputs for it again, the same bytes, at most once per RESEND_S (a flood of
requests, or requests drawn by the copies, re-send nothing more). Receivers take the first message of a stamp and drop the
copies (Inbox: counted as duplicates, not as rejected; the recorder: an identical copy is not
written twice).

Flow. The recorder publishes on /kb/recorded (std_msgs/Header: stamp = the newest period it has
received on every stamped loop topic, frame_id = the token of that stamp). With `record_window` W > 0 the plant
does not publish period t before the recorder has reached t - W periods: a slow recorder slows
the loop instead of falling more than LOOP_DEPTH messages behind a publisher, where reliable
KEEP_LAST DDS would drop what it had not taken.
"""
from __future__ import annotations

import hashlib
import hmac
import os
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
SECRET_ENV = "KB_RUN_SECRET"  # the run's secret, set by kb_run for its nodes


def token(*fields) -> str:
    """The HMAC-SHA256 (hex, 128 bits) of fields under the run's secret (SECRET_ENV)."""
    key = os.environ.get(SECRET_ENV, "").encode()
    return hmac.new(key, "\x1f".join(map(str, fields)).encode(), hashlib.sha256).hexdigest()[:32]


def resend_request(node_name: str, ns: int) -> Header:
    """node_name's request for period ns on /kb/resend, with its token."""
    msg = Header(frame_id=f"{node_name} {token('resend', node_name, ns)}")
    set_stamp(msg.stamp, ns)
    return msg


def genuine_request(msg: Header) -> bool:
    name, _, mac = msg.frame_id.partition(" ")
    return hmac.compare_digest(mac, token("resend", name, to_ns(msg.stamp)))


def progress_message(ns: int) -> Header:
    """The recorder's progress (period ns received on every loop topic) on /kb/recorded."""
    msg = Header(frame_id=token("recorded", ns))
    set_stamp(msg.stamp, ns)
    return msg


def genuine_progress(msg: Header) -> bool:
    return hmac.compare_digest(msg.frame_id, token("recorded", to_ns(msg.stamp)))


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
            name = self._node.get_name()
            self._pub.publish(KeyValue(key=name, value=token("ready", name, self._run_id)))

    def started(self):
        """The node handled its first period: no more announcements (idempotent)."""
        if self._timer is not None:  # cancelled, not destroyed: a spin loop may hold its handle (kb_common.lean)
            self._timer.cancel()
            self._timer = None


class ReadyNodes:
    """Which of `wanted` have announced themselves on /kb/ready with the token of run_id; `forged`
    counts the announcements of a wanted node with another token."""

    def __init__(self, node, run_id: str, wanted, on_change: Callable[[], None] = lambda: None):
        self.run_id, self.wanted, self.seen = run_id, frozenset(wanted), set()
        self.forged = 0
        self._on_change = on_change
        node.create_subscription(KeyValue, READY, self._on_ready, CONTROL_QOS)

    def _on_ready(self, msg: KeyValue):
        if msg.key not in self.wanted:
            return
        if not hmac.compare_digest(msg.value, token("ready", msg.key, self.run_id)):
            self.forged += 1
            return
        if msg.key in self.seen:
            return
        self.seen.add(msg.key)
        self._on_change()

    def missing(self) -> list[str]:
        return sorted(self.wanted - self.seen)


class RecorderProgress:
    """Plant side of the flow control: `allows(t_ns)` once the recorder is within the window."""

    def __init__(self, node, run_id: str, window_periods: int, period_ns: int, on_progress: Callable[[], None]):
        self.window_ns = window_periods * period_ns
        self.recorded_ns = -period_ns  # nothing recorded yet: period 0 is within any window
        self.forged = 0
        self._on_progress = on_progress
        if window_periods:
            node.create_subscription(Header, RECORDED, self._on_recorded, CONTROL_QOS)

    def _on_recorded(self, msg: Header):
        if not genuine_progress(msg):
            self.forged += 1
            return
        ns = to_ns(msg.stamp)
        if ns > self.recorded_ns:
            self.recorded_ns = ns
            self._on_progress()

    def allows(self, t_ns: int) -> bool:
        return not self.window_ns or t_ns - self.recorded_ns <= self.window_ns


class ProgressPublisher:
    """Recorder side of the flow control: publishes its progress every EVERY messages taken."""

    EVERY = 200  # messages (about 12 periods of the loop's 17 topics)

    def __init__(self, node):
        self._pub = node.create_publisher(Header, RECORDED, CONTROL_QOS)
        self._count, self._sent = 0, -1

    def taken(self, newest_complete_ns: Callable[[], int]):
        self._count += 1
        if self._count % self.EVERY:
            return
        ns = newest_complete_ns()
        if ns > self._sent:
            self._sent = ns
            self._pub.publish(progress_message(ns))


class Resender:
    """A node's side of the recovery: `publish(ns, outputs)` publishes a period's outputs and keeps
    them; a request for that period publishes them again, once per RESEND_S at most. `done()` once
    per period handled; `waiting_for()` gives the stamp the node waits for (None: nothing to ask
    for). `forged` counts requests without the run's token, `held` those within the window."""

    def __init__(self, node, waiting_for: Callable[[], int | None], enabled: bool = True):
        self._node, self._waiting_for = node, waiting_for
        self._last = (None, ())  # (stamp, ((publisher, bytes), ...)) of the last period published
        self._progress = time.monotonic()
        self._resent_at = None  # wall time of the last re-send of the last period
        self.requested = self.resent = self.forged = self.held = 0  # for /diagnostics
        if enabled:  # in real time periods are skipped, never waited for
            self._pub = node.create_publisher(Header, RESEND, CONTROL_QOS)
            node.create_subscription(Header, RESEND, self._on_request, CONTROL_QOS)
            node.create_timer(RESEND_S, self._check)

    def publish(self, ns: int, outputs):
        outputs = tuple(outputs)
        for pub, data in outputs:
            pub.publish(data)
        self._last = (ns, outputs)
        self._resent_at = None

    def done(self):
        self._progress = time.monotonic()

    def _check(self):
        ns = self._waiting_for()
        if ns is None or time.monotonic() - self._progress < RESEND_S:
            return
        self._pub.publish(resend_request(self._node.get_name(), ns))
        self.requested += 1
        self._resend(ns)  # its own outputs too: what the others wait for may be lost on the way out
        self._progress = time.monotonic()

    def _on_request(self, msg: Header):
        if genuine_request(msg):
            self._resend(to_ns(msg.stamp))
        else:
            self.forged += 1

    def _resend(self, ns: int):
        last_ns, outputs = self._last
        if ns != last_ns:
            return
        now = time.monotonic()
        if self._resent_at is not None and now - self._resent_at < RESEND_S:
            self.held += 1
            return
        self._resent_at = now
        for pub, data in outputs:
            pub.publish(data)
        self.resent += 1
