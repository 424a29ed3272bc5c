"""kb_bag: `ros2 bag` for this suite (the ros2 CLI and rosbag2 are not on PyPI; bags are rosbag2
version 9, MCAP, written and read with rosbags).

    kb_bag record [-a | TOPIC ...] -o BAG     record any graph until Ctrl-C (or SIGTERM)
    kb_bag info BAG                           duration, start, end, messages per topic (any rosbag2 bag)
    kb_bag play BAG [--rate R] [--topics T ...] [--clock [HZ]] [--loop]
                                              republish with the recorded QoS
    kb_bag analyze BAG ...                    kb_bag_analyze: metrics, figures, report
    kb_bag recover BAG ...                    kb_bag_recover: close a bag whose recorder was killed

Errors print one line `kb_bag: error: ...` on stderr and exit 1; bad arguments exit 2.
"""
from __future__ import annotations

import sys

from kb_ros2cli.api.tool import command_main
from kb_ros2cli.verb.bag import analyze, forward, info, play, record, recover

PROG = "kb_bag"
VERBS = {"record": record, "info": info, "play": play, "analyze": analyze, "recover": recover}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] in ("analyze", "recover"):  # their own tools' options and help, unchanged
        return forward.exec_tool(VERBS[argv[0]].TOOL, argv[1:])
    return command_main(PROG, __doc__, VERBS, argv)


if __name__ == "__main__":
    sys.exit(main())
