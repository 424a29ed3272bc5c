"""kb_topic hz TOPIC: receive rate in wall time, and in the messages' header stamps (sim time)."""
from __future__ import annotations

import math
import time

from kb_ros2cli.api.messages import stamp_ns
from kb_ros2cli.api.sampling import Window, add_sampling_arguments, check_sampling, sample
from kb_ros2cli.api.tool import tool_node

HELP = "print the rate of a topic"
check = check_sampling


def add_arguments(parser):
    add_sampling_arguments(parser, "statistics")


class RateStats(Window):
    """ros2 topic hz statistics over the last `window` arrival times (ns)."""

    def __init__(self, window: int):
        super().__init__(max(2, window) + 1)

    def summary(self):
        """(rate Hz, min s, max s, std dev s, number of intervals) or None before two messages."""
        t = self.values
        deltas = [(b - a) / 1e9 for a, b in zip(t, t[1:])]
        if not deltas:
            return None
        mean = sum(deltas) / len(deltas)
        std = math.sqrt(sum((d - mean) ** 2 for d in deltas) / len(deltas))
        rate = 1.0 / mean if mean > 0 else math.inf
        return rate, min(deltas), max(deltas), std, len(deltas)


def stats_lines(label: str, summary) -> list[str]:
    rate, lo, hi, std, n = summary
    return [f"average rate: {rate:.3f} ({label})", f"\tmin: {lo:.6f}s max: {hi:.6f}s std dev: {std:.6f}s window: {n}"]


def run(args) -> int:
    wall, stamps = RateStats(args.window), RateStats(args.window)

    def on_message(msg):
        wall.add(time.monotonic_ns())
        ns = stamp_ns(msg)
        if ns is not None:
            stamps.add(ns)

    def report():
        summary = wall.summary()
        if summary is None:
            return
        lines = stats_lines("wall time, msgs/s", summary)
        if (s := stamps.summary()) is not None:
            lines += stats_lines("header stamps, msgs per sim second", s)
        print("\n".join(lines), flush=True)

    with tool_node(args.prog) as (node, executor):
        sample(node, executor, args, on_message, report)
    return 0
