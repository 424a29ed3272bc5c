"""Validated lock-step inputs: every message is checked before the loop uses it.

A message with a wrong frame_id, a stamp off the period grid, or a stamp that is not the next
period of the lock-step loop (older, or ahead) is dropped: its envelope is bad, it belongs to no
period the loop is at. The loop starts at stamp 0 (`first_ns`). In real time (`lockstep` false)
any stamp newer than the last period is accepted, on the grid or not. A message
with NaN or Inf values is rejected but still marks its period, as None, so that the node can
coast (filter), hold (plant) or stop safely (controller) instead of stalling. Every rejection is
counted by reason, for /diagnostics. A second message of a stamp the inbox holds or has just
handled is a copy (a re-send after a lost message, kb_common.lockstep): dropped, and counted in
`duplicates`, not as rejected.
"""
from __future__ import annotations

import math
from collections import Counter
from typing import Callable

from kb_common.stamps import to_ns
from kb_common.sync import StampSync


def values(msg) -> list:
    """The float payload of the suite's message types."""
    if hasattr(msg, "wrench"):
        w = msg.wrench
        return [w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z]
    if hasattr(msg, "twist"):
        t = msg.twist
        return [t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z]
    if hasattr(msg, "accel"):
        a = msg.accel
        return [a.linear.x, a.linear.y, a.linear.z, a.angular.x, a.angular.y, a.angular.z]
    if hasattr(msg, "pose"):
        p, o = msg.pose.position, msg.pose.orientation
        return [p.x, p.y, p.z, o.x, o.y, o.z, o.w]
    if hasattr(msg, "position") and hasattr(msg, "velocity"):  # JointState
        return list(msg.position) + list(msg.velocity)
    return []


class Inbox:
    def __init__(self, names, on_complete: Callable[[int, dict], None], frame_id: str, period_ns: int,
                 expected_sizes: dict | None = None, first_ns: int = 0, lockstep: bool = True,
                 rejected: Counter | None = None):
        """lockstep False (real time): any newer stamp is accepted (on the grid or not: a robot
        driver's clock), periods may be skipped. `rejected` may be shared by several inboxes of a node."""
        self.sync = StampSync(names, on_complete)
        self.sync.last_ns = first_ns - period_ns  # the next period expected is first_ns
        self.frame_id = frame_id
        self.period_ns = period_ns
        self.lockstep = lockstep
        self.expected_sizes = expected_sizes or {}
        self.rejected = Counter() if rejected is None else rejected
        self.duplicates = 0

    def offer(self, name: str, msg):
        ns = to_ns(msg.header.stamp)
        if self._copy(name, ns):
            self.duplicates += 1
            return
        reason = self._envelope_problem(msg, ns)
        if reason:
            self.rejected[f"{name}: {reason}"] += 1
            return
        payload = values(msg)
        size = self.expected_sizes.get(name)
        if not all(math.isfinite(v) for v in payload) or (size is not None and len(payload) != size):
            self.rejected[f"{name}: non-finite or missing values"] += 1
            msg = None
        if not self.sync.add(name, msg, ns):
            self.rejected[f"{name}: duplicate or stale stamp"] += 1

    def put(self, name: str, value, ns: int):
        """A value of period ns that this process computed itself from inputs it validated (an
        in-process handoff, kb_force_control.controller_side): no envelope to check, only paired."""
        if not self.sync.add(name, value, ns):
            self.rejected[f"{name}: duplicate or stale stamp"] += 1

    def _copy(self, name: str, ns: int) -> bool:
        """Whether a message of name's stamp ns is held or was handled in the last two periods."""
        last = self.sync.last_ns
        return last - 2 * self.period_ns < ns <= last or self.sync.holds(name, ns)

    def waiting_for(self) -> int | None:
        """The stamp of the period the inbox waits for, once the loop has reached this node (a
        period handled or one in part held); None before."""
        started = self.sync.last_ns >= 0 or self.sync.newest_pending()[0] is not None
        return self.sync.last_ns + self.period_ns if started else None

    def _envelope_problem(self, msg, ns: int) -> str | None:
        if msg.header.frame_id != self.frame_id:
            return f"frame_id '{msg.header.frame_id}' is not '{self.frame_id}'"
        if ns < 0 or (self.lockstep and ns % self.period_ns):  # a driver's clock need not be on the grid
            return "stamp off the period grid"
        last = self.sync.last_ns
        if ns <= last:
            return "stamp not newer than the last period"
        if self.lockstep and ns != last + self.period_ns:
            return "stamp ahead of the next period"
        return None
