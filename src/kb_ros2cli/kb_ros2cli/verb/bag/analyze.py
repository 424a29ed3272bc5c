"""kb_bag analyze ...: kb_bag_analyze (metrics, Fig. 4-9, report) under ros2 bag's verb style."""
from __future__ import annotations

from kb_ros2cli.verb.bag import forward

HELP = "metrics, figures and a report from bags (kb_bag_analyze; see kb_bag analyze --help)"
TOOL = "kb_bag_analyze"
add_arguments = forward.add_arguments


def run(args) -> int:
    return forward.exec_tool(TOOL, args.rest)
