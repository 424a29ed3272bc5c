"""kb_bag analyze ...: kb_bag_analyze (metrics, Fig. 4-9, report) under ros2 bag's verb style."""
from __future__ import annotations

from kb_ros2cli.verb.bag.forward import add_arguments, exec_tool  # noqa: F401 - add_arguments: the verb's

HELP = "metrics, figures and a report from bags (kb_bag_analyze; see kb_bag analyze --help)"


def forward(argv) -> int:
    return exec_tool("kb_bag_analyze", argv)


def run(args) -> int:
    return forward(args.rest)
