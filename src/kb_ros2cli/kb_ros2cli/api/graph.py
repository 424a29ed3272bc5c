"""Graph queries of the verbs: discovery, topics, nodes, services, and QoS that matches a topic's
publishers (rclpy's graph API on the tool's own node)."""
from __future__ import annotations

import time

from kb_common.topics import PARAMETER_EVENTS, loop_topics
from kb_ros2cli.api.tool import CliError

DISCOVERY_S = 2.0  # Fast DDS here: most participants within 0.3 s, some only at the next
                  # 3 s announcement; --wait 3.5 sees everything


def topic_types(node) -> dict:
    return {name: types for name, types in node.get_topic_names_and_types()}


def spin_for(executor, seconds: float):
    deadline = time.monotonic() + seconds
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return
        executor.spin_once(timeout_sec=min(left, 0.1))


def discover(node, executor, wait: float):
    """Give discovery `wait` seconds, then more (up to 3 s) while the graph still changes (1 s
    without change ends it) or holds no node but this one."""
    start = time.monotonic()
    spin_for(executor, wait)
    seen, stable_since = None, time.monotonic()
    while time.monotonic() - start < wait + 3.0:
        graph = frozenset(topic_types(node)) | frozenset(node.get_node_names())
        if graph != seen:
            seen, stable_since = graph, time.monotonic()
        alone = len(node.get_node_names()) <= 1
        if time.monotonic() - stable_since >= (1.5 if alone else 1.0):
            return
        executor.spin_once(timeout_sec=0.05)


def add_wait(parser):
    parser.add_argument("--wait", type=float, default=DISCOVERY_S, metavar="SECONDS",
                        help=f"time given to discovery before answering (default {DISCOVERY_S:g})")


def wait_for_publisher(node, executor, topic: str, timeout: float) -> str:
    """The type of topic once it has a publisher; CliError naming the topic after timeout s."""
    deadline = time.monotonic() + timeout
    while True:
        types = topic_types(node).get(topic)
        if types and node.count_publishers(topic) > 0:
            if len(types) > 1:
                raise CliError(f"topic {topic} has more than one type: {', '.join(types)}")
            return types[0]
        if time.monotonic() >= deadline:
            known = "is known but has no publisher" if types else "does not exist (no publisher)"
            raise CliError(f"topic {topic} {known} within {timeout:g} s (see kb_topic list)")
        executor.spin_once(timeout_sec=0.1)


def wait_for_topic(node, executor, topic: str, timeout: float) -> list:
    """The types of topic once any endpoint has it; CliError after timeout s."""
    deadline = time.monotonic() + timeout
    while not (types := topic_types(node).get(topic)):
        if time.monotonic() >= deadline:
            raise CliError(f"topic {topic} does not exist within {timeout:g} s (see kb_topic list)")
        executor.spin_once(timeout_sec=0.1)
    return types


def choose_qos(node, topic: str, history: bool):
    """A QoS that matches the publishers of topic. history=False: volatile (no old messages)."""
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
                           qos_profile_parameter_events)

    from kb_common.qos import LOOP_QOS

    if topic in {t for t, _ in loop_topics()}:
        profile = LOOP_QOS
    elif topic == PARAMETER_EVENTS:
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


def visible_nodes(node) -> list[str]:
    """Full names of the graph's nodes, without hidden ones (a leading underscore: the tools' own)."""
    names = {f"{ns.rstrip('/')}/{name}" for name, ns in node.get_node_names_and_namespaces()
             if not name.startswith("_")}
    return sorted(names)


def split_node(full: str) -> tuple[str, str]:
    """'/ns/name' or 'name' -> ('name', '/ns')."""
    full = "/" + full.strip().lstrip("/")
    ns, _, name = full.rpartition("/")
    return name, ns or "/"


def require_node(node, executor, full: str, timeout: float) -> tuple[str, str]:
    """(name, namespace) of a node once the graph has it; CliError naming it after timeout s."""
    name, ns = split_node(full)
    deadline = time.monotonic() + timeout
    while (name, ns) not in set(node.get_node_names_and_namespaces()):
        if time.monotonic() >= deadline:
            raise CliError(f"node {full if full.startswith('/') else '/' + full} is not in the graph within "
                           f"{timeout:g} s (see kb_node list)")
        executor.spin_once(timeout_sec=0.1)
    spin_for(executor, 0.5)  # its endpoints are announced with it, a little later on a busy machine
    return name, ns


def service_types(node) -> dict:
    return {name: types for name, types in node.get_service_names_and_types()}


def wait_for_service_type(node, executor, service: str, timeout: float) -> str:
    deadline = time.monotonic() + timeout
    while not (types := service_types(node).get(service)):
        if time.monotonic() >= deadline:
            raise CliError(f"service {service} does not exist within {timeout:g} s (see kb_service list)")
        executor.spin_once(timeout_sec=0.1)
    return types[0]
