"""kb_bag recover ...: kb_bag_recover (a closed bag from one whose MCAP was never closed)."""
from __future__ import annotations

from kb_ros2cli.verb.bag.forward import add_arguments, exec_tool  # noqa: F401 - add_arguments: the verb's

HELP = "close a bag whose recorder was killed (kb_bag_recover; see kb_bag recover --help)"


def forward(argv) -> int:
    return exec_tool("kb_bag_recover", argv)


def run(args) -> int:
    return forward(args.rest)
