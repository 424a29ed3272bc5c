"""kb_topic: `ros2 topic` for this suite (the ros2 CLI is not on PyPI), for looking at a running system.

    kb_topic list [-t]                       topics of the graph (with their types)
    kb_topic echo TOPIC [--once] [-n N]      messages as YAML, `---` after each
    kb_topic hz TOPIC [--window N] [-n COUNT]
                                             receive rate in wall time, and in the messages'
                                             header stamps (sim time) when they have one
    kb_topic bw TOPIC [--window N] [-n COUNT]
                                             bandwidth: bytes per second and message sizes
    kb_topic info TOPIC [-v]                 type, publishers and subscribers (-v: nodes, QoS)
    kb_topic type TOPIC                      the topic's type
    kb_topic pub TOPIC TYPE [YAML] [--once | -t N] [-r HZ]
                                             publish a message (fields as YAML)

Subscriptions use a QoS compatible with the publishers: the suite's loop topics are read with
LOOP_QOS (so `echo` also gets the history a transient-local publisher keeps), /parameter_events
with rclpy's parameter-events profile, any other topic with the reliability and durability its
publishers offer. `echo`/`hz`/`bw` wait --timeout seconds (default 5) for a publisher of TOPIC;
none is an error (exit 1). Ctrl-C ends quietly with status 0. Uses the environment's ROS_DOMAIN_ID.
"""
from __future__ import annotations

import sys

from kb_ros2cli.api.tool import command_main
from kb_ros2cli.verb.topic import bw, echo, hz, info, pub, type as type_verb
from kb_ros2cli.verb.topic import list as list_verb

PROG = "kb_topic"
VERBS = {"list": list_verb, "echo": echo, "hz": hz, "bw": bw, "info": info, "type": type_verb, "pub": pub}


def main(argv=None) -> int:
    return command_main(PROG, __doc__, VERBS, argv)


if __name__ == "__main__":
    sys.exit(main())
