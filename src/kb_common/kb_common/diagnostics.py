"""/diagnostics of a node: its rate, missed periods, rejected messages and its own status.

Published once a second (wall clock) as diagnostic_msgs/DiagnosticArray with one status named
after the node, stamped with the latest sim time the node has seen.
"""
from __future__ import annotations

import time
from collections import Counter
from typing import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from kb_common.stamps import seconds, set_stamp
from kb_common import topics

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


class NodeDiagnostics:
    """`tick(ns)` once per period; `status()` of the node gives (level, message, {key: value})."""

    def __init__(self, node, status: Callable[[], tuple], period_ns: int | None = None,
                 rejected: Counter | None = None):
        """rejected: the node's rejected messages by reason (an Inbox's `rejected`), if it counts them."""
        self.node = node
        self._status = status
        self.period_ns = period_ns
        self.rejected = rejected
        self.periods = 0
        self.missed = 0
        self.last_ns = None
        self.foreign = []  # foreign publishers on the node's inputs, described (kb_common.graph_watch)
        self._window = (time.monotonic(), 0)
        self._pub = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        node.create_timer(1.0, self.publish)

    def tick(self, ns: int):
        if self.last_ns is not None and self.period_ns and ns - self.last_ns > self.period_ns:
            self.missed += (ns - self.last_ns) // self.period_ns - 1
        self.last_ns = ns
        self.periods += 1

    def _recovery(self) -> dict:
        """The lock-step recovery's counts (kb_common.lockstep), once there are any: re-send
        requests the node made, periods it published again, requests within the re-send window
        (held) or without the run's token (forged), copies its inbox dropped."""
        resender, inbox = getattr(self.node, "resender", None), getattr(self.node, "inbox", None)
        counts = {"re-send requests": getattr(resender, "requested", 0), "periods re-sent": getattr(resender, "resent", 0),
                  "re-send requests held": getattr(resender, "held", 0),
                  "forged re-send requests": getattr(resender, "forged", 0),
                  "copies dropped": getattr(inbox, "duplicates", 0)}
        return counts if any(counts.values()) else {}

    def publish(self):
        now = time.monotonic()
        t0, n0 = self._window
        rate = (self.periods - n0) / max(now - t0, 1e-9)
        self._window = (now, self.periods)
        level, message, extra = self._status()
        values = {"periods": self.periods, "rate (periods per wall s)": f"{rate:.1f}", "missed periods": self.missed,
                  "sim time (s)": f"{seconds(self.last_ns or 0):.3f}"}
        if self.rejected is not None:
            total = sum(self.rejected.values())
            values["rejected messages"] = total
            values.update({f"rejected {k}": n for k, n in sorted(self.rejected.items())})
            if total and level == OK:
                level, message = WARN, f"{message}; {total} message(s) rejected"
        values.update(self._recovery())
        values.update(extra)
        if self.foreign:  # whatever else the node reports: its inputs are not the suite's alone
            level, message = ERROR, f"FOREIGN PUBLISHER {self.foreign[0]}; {message}"
            values.update({f"{topics.FOREIGN_KEY} {i + 1}": f for i, f in enumerate(self.foreign)})
        status = DiagnosticStatus(level=level, name=self.node.get_name(), message=message,
                                  hardware_id=topics.HARDWARE_ID,
                                  values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
        array = DiagnosticArray(status=[status])
        set_stamp(array.header.stamp, self.last_ns or 0)
        self._pub.publish(array)
