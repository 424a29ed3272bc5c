"""kb_bag info BAG: as ros2 bag info, for any rosbag2 bag (MCAP or SQLite 3; a directory or its file)."""
from __future__ import annotations

from kb_ros2cli.api.bag import info_text

HELP = "print a bag's duration, start, end and messages per topic"


def add_arguments(parser):
    parser.add_argument("bag", metavar="BAG", help="a bag directory, or its .mcap/.db3 file")


def run(args) -> int:
    print(info_text(args.bag))
    return 0
