"""kb_bag record [-a | TOPIC ...] -o BAG: record any graph into a rosbag2 bag (MCAP), as ros2 bag record.

Topics are subscribed as their publishers appear (checked every 0.5 s), with a QoS that matches
them (kb_ros2cli.api.graph.choose_qos), their offered QoS kept in the bag for `kb_bag play`.
Messages are taken serialized and logged at their reception time (the wall clock, ns since the
epoch), as rosbag2 does. Ctrl-C or SIGTERM closes the bag with its metadata.yaml; a summary goes
to stderr. A topic whose type is not installed here is left out, with a warning.
"""
from __future__ import annotations

import signal
import sys
import time

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from kb_ros2cli.api.bag import offered_qos
from kb_ros2cli.api.graph import choose_qos, topic_types
from kb_ros2cli.api.messages import message_class
from kb_ros2cli.api.tool import CliError, tool_node

HELP = "record topics into a bag (MCAP) until Ctrl-C"
POLL_S = 0.5  # s wall between looks at the graph for new publishers


def add_arguments(parser):
    parser.add_argument("topics", nargs="*", metavar="TOPIC", help="topics to record")
    parser.add_argument("-a", "--all", action="store_true", help="record every topic of the graph")
    parser.add_argument("-o", "--output", required=True, metavar="BAG", help="the bag to write (must not exist)")


def check(args):
    if args.all == bool(args.topics):
        return "give either -a or the topics to record"
    return None


class BagRecorder:
    """Subscribes node to the wanted topics as they appear and writes what comes."""

    def __init__(self, node, path: str, wanted):
        self.node, self.wanted = node, wanted  # wanted: a set of names, or None for all
        try:
            self.writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
            self.writer.open()
        except Exception as err:  # noqa: BLE001 - rosbags' WriterError (e.g. the path exists)
            raise CliError(f"cannot open the bag {path}: {err}") from None
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.counts: dict[str, int] = {}
        self.skipped: set = set()

    def look(self):
        for topic, types in topic_types(self.node).items():
            if topic in self.counts or topic in self.skipped or (self.wanted is not None and topic not in self.wanted):
                continue
            infos = self.node.get_publishers_info_by_topic(topic)
            if infos:
                self._subscribe(topic, types[0], infos)

    def _subscribe(self, topic: str, msgtype: str, infos):
        try:
            cls = message_class(msgtype)
            conn = self.writer.add_connection(topic, msgtype, typestore=self.typestore,
                                              offered_qos_profiles=[offered_qos(i.qos_profile) for i in infos])
        except Exception as err:  # noqa: BLE001 - not installed, or unknown to rosbags' typestore
            self.skipped.add(topic)
            print(f"kb_bag: warning: not recording {topic} ({msgtype}): {' '.join(str(err).split())}", file=sys.stderr)
            return
        self.counts[topic] = 0

        def write(data: bytes):
            self.writer.write(conn, time.time_ns(), data)
            self.counts[topic] += 1

        self.node.create_subscription(cls, topic, write, choose_qos(self.node, topic, history=True), raw=True)
        print(f"kb_bag: recording {topic} ({msgtype})", file=sys.stderr, flush=True)

    def close(self, path: str):
        self.writer.close()
        total = sum(self.counts.values())
        print(f"kb_bag: closed {path}: {total} messages on {len(self.counts)} topics", file=sys.stderr)


def run(args) -> int:
    # a signal ends the loop between two messages (an exception raised inside a write could cut one)
    stop = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.append(True))
    with tool_node(args.prog) as (node, executor):
        recorder = BagRecorder(node, args.output, None if args.all else set(args.topics))
        try:
            while not stop:
                recorder.look()
                deadline = time.monotonic() + POLL_S
                while time.monotonic() < deadline and not stop:
                    executor.spin_once(timeout_sec=0.05)
        finally:
            recorder.close(args.output)
    return 0
