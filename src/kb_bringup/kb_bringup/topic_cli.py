"""kb_topic: `ros2 topic` for this suite (the ros2 CLI is not on PyPI), for looking at a running system.

    kb_topic list [-t]                       topics of the graph (with their types)
    kb_topic echo TOPIC [--once] [-n N]      messages as YAML, `---` after each
    kb_topic hz TOPIC [--window N] [-n COUNT]
                                             receive rate in wall time, and in the messages'
                                             header stamps (sim time) when they have one

Subscriptions use a QoS compatible with the publishers: the suite's loop topics are read with
LOOP_QOS (so `echo` also gets the history a transient-local publisher keeps), /parameter_events
with rclpy's parameter-events profile, any other topic with the reliability and durability its
publishers offer. `echo`/`hz` wait --timeout seconds (default 5) for a publisher of TOPIC; none
is an error (exit 1). Ctrl-C ends quietly with status 0. Uses the environment's ROS_DOMAIN_ID.
"""
from __future__ import annotations

import argparse
import array
import math
import sys
import time
from importlib import import_module

import yaml

from kb_bringup.cli import CliError, run_tool, timeout_refused, tool_node

PROG = "kb_topic"
DISCOVERY_S = 2.0  # Fast DDS here: most participants within 0.3 s, some only at the next
                  # 3 s announcement; --wait 3.5 sees everything


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description="Topics of a running system (like ros2 topic).")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("list", help="list the topics of the graph")
    p.add_argument("-t", "--show-types", action="store_true", help="also print each topic's type")
    p.add_argument("--wait", type=float, default=DISCOVERY_S, metavar="SECONDS",
                   help=f"time given to discovery before listing (default {DISCOVERY_S})")
    for name, text in (("echo", "print the messages of a topic"), ("hz", "print the rate of a topic")):
        p = sub.add_parser(name, help=text, description=text)
        p.add_argument("topic", metavar="TOPIC")
        p.add_argument("--timeout", type=float, default=5.0, metavar="SECONDS",
                       help="how long to wait for a publisher of TOPIC (default 5)")
    echo = sub.choices["echo"]
    echo.add_argument("--once", action="store_true", help="print one message and exit")
    echo.add_argument("-n", "--count", type=int, metavar="N", help="print N messages and exit")
    hz = sub.choices["hz"]
    hz.add_argument("--window", "-w", type=int, default=10000, metavar="N",
                    help="number of most recent messages the statistics use (default 10000)")
    hz.add_argument("-n", "--count", type=int, metavar="COUNT",
                    help="receive COUNT messages, print the statistics once and exit")
    return parser


# --- messages as text ---------------------------------------------------------------------------

def to_plain(value):
    """A ROS message (or field value) as plain dicts, lists and scalars, fields in message order."""
    if hasattr(value, "get_fields_and_field_types"):
        return {name: _field(getattr(value, name), kind) for name, kind in value.get_fields_and_field_types().items()}
    if isinstance(value, (list, tuple, array.array)) or type(value).__module__ == "numpy":
        if hasattr(value, "tolist"):
            value = value.tolist()
        if isinstance(value, (list, tuple)):
            return [to_plain(v) for v in value]
        return value  # a numpy scalar turned into a Python one
    if isinstance(value, bytes):
        return list(value)
    return value


def _field(value, kind: str):
    """A field as plain data; a single `byte` (rclpy: bytes of length 1, e.g. DiagnosticStatus.level) as its number."""
    if kind == "octet" and isinstance(value, bytes) and len(value) == 1:
        return value[0]
    return to_plain(value)


def message_text(msg) -> str:
    plain = to_plain(msg)
    if not isinstance(plain, dict) or not plain:
        return yaml.safe_dump(plain, default_flow_style=False, allow_unicode=True)
    return yaml.safe_dump(plain, default_flow_style=False, sort_keys=False, allow_unicode=True, width=1_000_000)


def message_class(type_name: str):
    """'geometry_msgs/msg/WrenchStamped' -> the Python class; CliError if not installed."""
    parts = type_name.split("/")
    if len(parts) != 3:
        raise CliError(f"cannot use message type {type_name!r}")
    package, kind, name = parts
    try:
        return getattr(import_module(f"{package}.{kind}"), name)
    except (ImportError, AttributeError):
        raise CliError(f"message type {type_name} is not installed here") from None


def stamp_ns(msg):
    """The message's own time (header.stamp, or Clock.clock) in ns, or None."""
    header = getattr(msg, "header", None)
    stamp = getattr(header, "stamp", None) if header is not None else getattr(msg, "clock", None)
    if stamp is None or not hasattr(stamp, "nanosec"):
        return None
    return stamp.sec * 1_000_000_000 + stamp.nanosec


# --- statistics ---------------------------------------------------------------------------------

class RateStats:
    """ros2 topic hz statistics over the last `window` arrival times (ns)."""

    def __init__(self, window: int):
        self.window = max(2, window)
        self.times: list[int] = []

    def add(self, t_ns: int):
        self.times.append(t_ns)
        if len(self.times) > self.window + 1:
            del self.times[0]

    def summary(self):
        """(rate Hz, min s, max s, std dev s, number of intervals) or None before two messages."""
        t = self.times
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


# --- the commands --------------------------------------------------------------------------------

def _topic_types(node) -> dict:
    return {name: types for name, types in node.get_topic_names_and_types()}


def _spin_for(executor, seconds: float):
    deadline = time.monotonic() + seconds
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return
        executor.spin_once(timeout_sec=min(left, 0.1))


def _wait_for_publisher(node, executor, topic: str, timeout: float) -> str:
    deadline = time.monotonic() + timeout
    while True:
        types = _topic_types(node).get(topic)
        if types and node.count_publishers(topic) > 0:
            if len(types) > 1:
                raise CliError(f"topic {topic} has more than one type: {', '.join(types)}")
            return types[0]
        if time.monotonic() >= deadline:
            known = "is known but has no publisher" if types else "does not exist (no publisher)"
            raise CliError(f"topic {topic} {known} within {timeout:g} s (see kb_topic list)")
        executor.spin_once(timeout_sec=0.1)


def choose_qos(node, topic: str, history: bool):
    """A QoS that matches the publishers of topic. history=False: volatile (no old messages)."""
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
                           qos_profile_parameter_events)

    from kb_bringup.suite import loop_topics
    from kb_common.qos import LOOP_QOS

    if topic in {t for t, _ in loop_topics()}:
        profile = LOOP_QOS
    elif topic == "/parameter_events":
        profile = qos_profile_parameter_events
    else:
        infos = node.get_publishers_info_by_topic(topic)
        reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
        latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
        profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100 if latched else 10,
                             reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
    if not history and profile.durability == DurabilityPolicy.TRANSIENT_LOCAL:
        profile = QoSProfile(history=profile.history, depth=profile.depth, reliability=profile.reliability,
                             durability=DurabilityPolicy.VOLATILE)
    return profile


def _discover(node, executor, wait: float):
    """Give discovery `wait` seconds, then more (up to 3 s) while the graph still changes (1 s
    without change ends it) or holds no node but this one."""
    start = time.monotonic()
    _spin_for(executor, wait)
    seen, stable_since = None, time.monotonic()
    while time.monotonic() - start < wait + 3.0:
        topics = frozenset(_topic_types(node))
        if topics != seen:
            seen, stable_since = topics, time.monotonic()
        alone = len(node.get_node_names()) <= 1
        if time.monotonic() - stable_since >= (1.5 if alone else 1.0):
            return
        executor.spin_once(timeout_sec=0.05)


def cmd_list(node, executor, args) -> int:
    _discover(node, executor, max(0.0, args.wait))
    for name, types in sorted(_topic_types(node).items()):
        print(f"{name} [{', '.join(types)}]" if args.show_types else name, flush=True)
    return 0


def cmd_echo(node, executor, args) -> int:
    limit = 1 if args.once else args.count
    type_name = _wait_for_publisher(node, executor, args.topic, args.timeout)
    cls = message_class(type_name)
    printed = [0]

    def on_message(msg):
        if limit is not None and printed[0] >= limit:
            return
        sys.stdout.write(message_text(msg) + "---\n")
        sys.stdout.flush()
        printed[0] += 1

    node.create_subscription(cls, args.topic, on_message, choose_qos(node, args.topic, history=True))
    while limit is None or printed[0] < limit:
        executor.spin_once(timeout_sec=0.1)
    return 0


def cmd_hz(node, executor, args) -> int:
    type_name = _wait_for_publisher(node, executor, args.topic, args.timeout)
    cls = message_class(type_name)
    wall, stamps = RateStats(args.window), RateStats(args.window)
    received = [0]

    def on_message(msg):
        if args.count is not None and received[0] >= args.count:
            return
        received[0] += 1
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

    node.create_subscription(cls, args.topic, on_message, choose_qos(node, args.topic, history=False))
    next_report = time.monotonic() + 1.0
    while args.count is None or received[0] < args.count:
        executor.spin_once(timeout_sec=0.1)
        if args.count is None and time.monotonic() >= next_report:
            next_report += 1.0
            report()
    report()
    return 0


def _run(args) -> int:
    with tool_node("kb_topic") as (node, executor):
        return {"list": cmd_list, "echo": cmd_echo, "hz": cmd_hz}[args.command](node, executor, args)


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    for option in ("count", "window"):
        if getattr(args, option, None) is not None and getattr(args, option) < 1:
            print(f"{PROG}: error: --{option} must be at least 1", file=sys.stderr)
            return 2
    if timeout_refused(PROG, getattr(args, "timeout", 1.0)):
        return 2
    return run_tool(PROG, lambda: _run(args))


if __name__ == "__main__":
    sys.exit(main())
