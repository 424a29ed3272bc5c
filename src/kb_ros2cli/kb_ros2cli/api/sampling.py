"""What `kb_topic hz` and `kb_topic bw` share: a window of samples, and a subscription that
reports once a second (or once, after COUNT messages)."""
from __future__ import annotations

import time

from kb_ros2cli.api.graph import choose_qos, wait_for_publisher
from kb_ros2cli.api.messages import message_class
from kb_ros2cli.api.tool import add_timeout


def add_sampling_arguments(parser, what: str):
    parser.add_argument("topic", metavar="TOPIC")
    add_timeout(parser, "a publisher of TOPIC")
    parser.add_argument("--window", "-w", type=int, default=10000, metavar="N",
                        help=f"number of most recent messages the {what} uses (default 10000)")
    parser.add_argument("-n", "--count", type=int, metavar="COUNT",
                        help="receive COUNT messages, print the statistics once and exit")


def check_sampling(args):
    for option in ("count", "window"):
        if getattr(args, option) is not None and getattr(args, option) < 1:
            return f"--{option} must be at least 1"
    return None


class Window:
    """The last `size` samples (ints); a deque's cost without its import."""

    def __init__(self, size: int):
        self.size = size
        self.values: list[int] = []

    def add(self, value: int):
        self.values.append(value)
        if len(self.values) > self.size:
            del self.values[0]


def sample(node, executor, args, on_message, report, raw: bool = False):
    """Subscribe to args.topic (no history: old messages would distort a rate), hand each message
    (bytes if raw) to on_message until args.count have come, calling report() once a second, and
    once at the end."""
    cls = message_class(wait_for_publisher(node, executor, args.topic, args.timeout))
    received = [0]

    def on_data(msg):
        if args.count is not None and received[0] >= args.count:
            return
        received[0] += 1
        on_message(msg)

    node.create_subscription(cls, args.topic, on_data, choose_qos(node, args.topic, history=False), raw=raw)
    next_report = time.monotonic() + 1.0
    while args.count is None or received[0] < args.count:
        executor.spin_once(timeout_sec=0.1)
        if args.count is None and time.monotonic() >= next_report:
            next_report += 1.0
            report()
    report()
