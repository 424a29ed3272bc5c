"""kb_bag recover ...: kb_bag_recover (a closed bag from one whose MCAP was never closed)."""
from __future__ import annotations

from kb_ros2cli.verb.bag import forward

HELP = "close a bag whose recorder was killed (kb_bag_recover; see kb_bag recover --help)"
TOOL = "kb_bag_recover"
add_arguments = forward.add_arguments


def run(args) -> int:
    return forward.exec_tool(TOOL, args.rest)
