"""Reading bags back in tests with rosbags (the same library users analyse them with), each bag
first checked against the suite's input limits (kb_common.bag_limits), as the suite's tools do."""
from __future__ import annotations

from pathlib import Path

import yaml
from rosbags.highlevel import AnyReader

from kb_common.bag_limits import check_bag


def _reader(bag: Path) -> AnyReader:
    check_bag(bag)
    return AnyReader([Path(bag)])


def read_topics(bag: Path, topics=None) -> dict:
    """{topic: [(log_ns, msg), ...]} deserialized with rosbags."""
    out = {}
    with _reader(bag) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, log_ns, raw in reader.messages(connections=conns):
            out.setdefault(conn.topic, []).append((log_ns, reader.deserialize(raw, conn.msgtype)))
    return out


def read_raw(bag: Path, topic: str) -> list:
    """[(log_ns, serialized bytes), ...] of one topic, as recorded."""
    with _reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [(log_ns, bytes(raw)) for _, log_ns, raw in reader.messages(connections=conns)]


def topic_types(bag: Path) -> dict:
    with _reader(bag) as reader:
        return {c.topic: c.msgtype for c in reader.connections}


def custom_data(bag: Path) -> dict:
    meta = yaml.safe_load((Path(bag) / "metadata.yaml").read_text())
    custom = meta["rosbag2_bagfile_information"]["custom_data"]
    return {k: yaml.safe_load(v) for k, v in custom.items()}


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
