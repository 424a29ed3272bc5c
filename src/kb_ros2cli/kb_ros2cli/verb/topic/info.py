"""kb_topic info TOPIC [-v]: type, publisher and subscription counts; -v each endpoint's node,
GID and QoS (as ros2 topic info)."""
from __future__ import annotations

from kb_ros2cli.api.graph import wait_for_topic
from kb_ros2cli.api.tool import add_timeout, tool_node

HELP = "print a topic's type, publishers and subscriptions"
INFINITE_NS = 2_147_483_647 * 1_000_000_000  # rmw's "infinite" duration, and anything beyond


def add_arguments(parser):
    parser.add_argument("topic", metavar="TOPIC")
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="each endpoint's node, GID and QoS")
    add_timeout(parser, "the topic to appear in the graph")


def _duration(d) -> str:
    ns = d.nanoseconds
    return "Infinite" if ns >= INFINITE_NS or ns == 0 else f"{ns} nanoseconds"


def qos_lines(qos) -> list[str]:
    depth = f" ({qos.depth})" if qos.history.name == "KEEP_LAST" and qos.depth else ""
    return ["QoS profile:", f"  Reliability: {qos.reliability.name}", f"  History (Depth): {qos.history.name}{depth}",
            f"  Durability: {qos.durability.name}", f"  Lifespan: {_duration(qos.lifespan)}",
            f"  Deadline: {_duration(qos.deadline)}", f"  Liveliness: {qos.liveliness.name}",
            f"  Liveliness lease duration: {_duration(qos.liveliness_lease_duration)}"]


def endpoint_lines(info, kind: str) -> list[str]:
    gid = ".".join(f"{b:02x}" for b in info.endpoint_gid)
    return [f"Node name: {info.node_name}", f"Node namespace: {info.node_namespace}",
            f"Topic type: {info.topic_type}", f"Endpoint type: {kind}", f"GID: {gid}", *qos_lines(info.qos_profile), ""]


def run(args) -> int:
    with tool_node(args.prog) as (node, executor):
        types = wait_for_topic(node, executor, args.topic, args.timeout)
        executor.spin_once(timeout_sec=0.2)  # the endpoints' details may trail the name by a moment
        pubs = node.get_publishers_info_by_topic(args.topic)
        subs = node.get_subscriptions_info_by_topic(args.topic)
        lines = [f"Type: {', '.join(types)}", "", f"Publisher count: {len(pubs)}", ""]
        if args.verbose:
            lines += [line for i in pubs for line in endpoint_lines(i, "PUBLISHER")]
        lines += [f"Subscription count: {len(subs)}"]
        if args.verbose:
            lines += [""] + [line for i in subs for line in endpoint_lines(i, "SUBSCRIPTION")]
        print("\n".join(lines).rstrip("\n"))
    return 0
