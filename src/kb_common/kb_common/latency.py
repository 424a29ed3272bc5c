"""A wall-clock robot's view of its controller: per period, the latency from the state's capture to
the command's arrival, and the periods whose command was missing (no rclpy import).

The robot (kb_run --realtime's plant, the driver emulator) calls `captured(stamp, wall)` when it
publishes the state of period `stamp`, `arrived(stamp, wall)` when the command of that stamp
arrives, and `tick(stamp)` when it applies a command at the start of the next period: that period
is missed when the command of `stamp` had not arrived by then. Wall times are monotonic ns.
"""
from __future__ import annotations

from array import array

import numpy as np

KEEP = 1000  # states whose command is still awaited
QUANTILES = (("p50", 50.0), ("p99", 99.0), ("p99.9", 99.9))


class CommandLatency:
    def __init__(self):
        self._captured = {}  # stamp -> wall ns of the states whose command has not arrived yet
        self._answered = set()  # stamps whose command arrived, until their period is ticked
        self.stamp_ns = array("q")  # the stamp of each command that arrived, in order of arrival
        self.latency_ns = array("q")  # and its latency
        self.periods = self.missed = 0
        self._ticked = -1  # the stamp of the last period ticked

    def captured(self, stamp_ns: int, wall_ns: int):
        self._captured[stamp_ns] = wall_ns

    def arrived(self, stamp_ns: int, wall_ns: int):
        start = self._captured.pop(stamp_ns, None)
        if start is not None:
            self.stamp_ns.append(stamp_ns)
            self.latency_ns.append(wall_ns - start)
            if stamp_ns > self._ticked:  # in time for its period
                self._answered.add(stamp_ns)

    def tick(self, stamp_ns: int):
        """The period after `stamp` starts: missed unless the command of `stamp` has arrived."""
        self.periods += 1
        self._ticked = stamp_ns
        if stamp_ns in self._answered:
            self._answered.discard(stamp_ns)
        else:
            self.missed += 1
        if len(self._captured) > KEEP:  # a command more than KEEP periods late is not waited for
            for old in sorted(self._captured)[:-KEEP]:
                del self._captured[old]

    @property
    def answered(self):
        """(stamp, latency ns) of every command that arrived."""
        return zip(self.stamp_ns, self.latency_ns)

    def summary(self) -> dict:
        """The statistics, in ms (NaN without any command), and the counts."""
        lat = np.frombuffer(self.latency_ns, dtype=np.int64) / 1e6
        out = {name: float(np.percentile(lat, q)) if lat.size else float("nan") for name, q in QUANTILES}
        out.update(worst=float(lat.max()) if lat.size else float("nan"), commands=int(lat.size),
                   periods=self.periods, missed=self.missed)
        return out


def describe(s: dict) -> str:
    """One line of `summary()`."""
    share = 100.0 * (s["periods"] - s["missed"]) / s["periods"] if s["periods"] else float("nan")
    return (f"command latency p50 {s['p50']:.3f} ms, p99 {s['p99']:.3f} ms, p99.9 {s['p99.9']:.3f} ms, worst "
            f"{s['worst']:.3f} ms; {s['missed']} of {s['periods']} periods missed their command "
            f"({share:.2f} % on time)")


def latency_values(s: dict) -> dict:
    """`summary()` as /diagnostics key-value pairs (read back by kb_run --realtime)."""
    return {f"command latency {name} (ms)": f"{s[name]:.3f}" for name in ("p50", "p99", "p99.9", "worst")} | {
        "periods without their command": s["missed"], "periods ticked": s["periods"]}
