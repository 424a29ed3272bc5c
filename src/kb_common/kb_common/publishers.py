"""Inputs from the expected publishers only: which publishers of a topic are not the suite's (no rclpy).

rclpy's message info carries no publisher identity, but the graph does: every publisher's node
name, namespace and GID (node.get_publishers_info_by_topic). The suite knows which node publishes
each loop topic (kb_common.topics.PUBLISHES) and which ones its control topics
(topics.CONTROL_PUBLISHERS), so a publisher of a watched topic is foreign when its node is
another, or when it has an expected node's name but not the GID first seen for that node on that
topic (a second process under the same name). The graph names an endpoint's node only once that
node's discovery data has arrived ("_NODE_NAME_UNKNOWN_" until then, for ever for a plain DDS
participant). An unnamed endpoint of a participant (the GID's first 12 bytes, its DDS GUID
prefix: one per process) that hosts a suite node already seen is waited for. The prefix also
holds the low 16 bits of its process's PID (Fast DDS: bytes 4-5, little-endian); kb_run lists
the suite's processes (SUITE_PIDS_ENV), and an unnamed endpoint of any other process is foreign
at once. Any other unnamed endpoint (the list not written yet) is foreign once it has stayed
unnamed for UNNAMED_S.
What this cannot tell: a process that takes the suite's node name before the suite's own node
starts and is then the only publisher (kb_run refuses to start when a suite name is taken:
graph_watch.squatters; docs/SECURITY.md: only DDS security can tell otherwise).
"""
from __future__ import annotations

import os
from dataclasses import dataclass

from kb_common.topics import publishers_of

UNKNOWN = "_NODE_NAME_UNKNOWN_"  # rmw's name of a node whose discovery data has not arrived
UNNAMED_S = 5.0  # s wall an unnamed publisher is given to be named (a suite node's took more than 1 s in CI)
PREFIX_HEX = 24  # the GID's first 12 bytes, hex: the DDS participant's GUID prefix
SUITE_PIDS_ENV = "KB_SUITE_PIDS"  # a file kb_run writes: the PIDs of the run's processes


def participant(gid: str) -> str:
    return gid[:PREFIX_HEX]


def prefix_pid(prefix: str) -> int:
    """The low 16 bits of the PID of the process of a Fast DDS GUID prefix (hex)."""
    return int.from_bytes(bytes.fromhex(prefix[8:12]), "little")


def suite_pids() -> frozenset | None:
    """The PIDs (low 16 bits) of the run's processes, from kb_run's list; None before it is written
    (or outside a run)."""
    path = os.environ.get(SUITE_PIDS_ENV)
    try:
        with open(path, encoding="ascii") as f:
            return frozenset(int(p) & 0xFFFF for p in f.read().split())
    except (TypeError, OSError, ValueError):
        return None


@dataclass(frozen=True)
class Publisher:
    node: str  # node name
    namespace: str  # node namespace, "/" for the suite's nodes
    gid: str  # endpoint GID, hex

    @property
    def full_name(self) -> str:
        return f"{self.namespace.rstrip('/')}/{self.node}"


@dataclass(frozen=True)
class Foreign:
    topic: str
    publisher: Publisher
    why: str

    def describe(self) -> str:
        return f"{self.topic} from node {self.publisher.full_name} (gid {self.publisher.gid}): {self.why}"


class PublisherWatch:
    """check(topic, publishers, now) -> the foreign publishers not reported before (each once);
    now: a monotonic wall time, s."""

    def __init__(self, topics, pids=suite_pids):
        self.expected = {t: tuple("/" + n for n in publishers_of(t)) for t in topics}
        self.pinned = {}  # (topic, node) -> GID of the expected node's publisher, as first seen
        self.foreign = {}  # (topic, gid) -> Foreign, every one seen
        self._unnamed = {}  # (topic, gid) -> when it was first seen without a node name
        self._suite_participants = set()  # GUID prefixes of the suite's publishers seen named
        self._pids = pids  # () -> the suite's PIDs (low 16 bits), or None: not known

    def check(self, topic: str, publishers, now: float) -> list[Foreign]:
        found = []
        for p in publishers:
            why = self._unnamed_problem(topic, p, now) if p.node == UNKNOWN else self._problem(topic, p)
            if why and (topic, p.gid) not in self.foreign:
                self.foreign[(topic, p.gid)] = Foreign(topic, p, why)
                found.append(self.foreign[(topic, p.gid)])
        return found

    def _unnamed_problem(self, topic: str, p: Publisher, now: float) -> str | None:
        first = self._unnamed.setdefault((topic, p.gid), now)
        prefix = participant(p.gid)
        if prefix in self._suite_participants:
            return None
        pids = self._pids()
        if pids is not None and prefix_pid(prefix) not in pids:
            return f"a publisher of no ROS node known to the graph, in a process that is not the suite's " \
                   f"(pid {prefix_pid(prefix)} mod 65536)"
        if now - first > UNNAMED_S:
            return f"a publisher of no ROS node known to the graph after {UNNAMED_S:g} s"
        return None

    def _problem(self, topic: str, p: Publisher) -> str | None:
        expected = self.expected[topic]
        if p.full_name not in expected:
            if len(expected) == 1:
                return f"not {expected[0]}, the suite's publisher of this topic"
            return f"not one of the suite's publishers of this topic ({', '.join(expected)})"
        pinned = self.pinned.setdefault((topic, p.full_name), p.gid)
        if p.gid != pinned:
            return f"a second publisher named {p.full_name} (its GID is not {pinned}, the one first seen)"
        self._suite_participants.add(participant(p.gid))
        return None
