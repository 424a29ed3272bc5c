"""Bags for the bag verbs (rosbags, any rosbag2 bag: a directory with metadata.yaml, or an .mcap
or .db3 file): opening one with a clear error, `ros2 bag info`'s text, and the QoS a topic was
offered with, kept in the bag (rosbag2's offered_qos_profiles) and used again when it is played."""
from __future__ import annotations

import time
from pathlib import Path

import yaml
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader

from kb_common.bag_limits import BagLimitError, check_bag, count_mismatches
from kb_common.topics import PARAMETER_EVENTS, loop_topics
from kb_ros2cli.api.tool import CliError

NS = 1_000_000_000


def open_reader(path: str) -> Reader:
    """An open rosbags Reader; CliError naming the bag and what is wrong with it (status 2: a bag
    past the suite's input limits, kb_common.bag_limits, checked before rosbags inflates anything)."""
    try:
        check_bag(path)
    except BagLimitError as err:
        raise CliError(str(err), status=2) from None
    except OSError as err:
        raise CliError(f"cannot read the bag {path}: {err.strerror}") from None
    try:
        reader = Reader(path)
        reader.open()
    except FileNotFoundError:
        raise CliError(f"no bag at {path}") from None
    except Exception as err:  # noqa: BLE001 - rosbags' ReaderError, or the YAML/OS error beneath it
        raise CliError(f"cannot read the bag {path}: {' '.join(str(err).split())}") from None
    return reader


def _stamp(ns: int) -> str:
    sec, nsec = divmod(ns, NS)
    return f"{time.strftime('%b %e %Y %H:%M:%S', time.localtime(sec))}.{nsec:09d} ({sec}.{nsec:09d})"


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024
    return ""


def storage_files(path: Path) -> list[Path]:
    return sorted(p for p in path.iterdir() if p.suffix in (".mcap", ".db3")) if path.is_dir() else [path]


def info_text(path: str) -> str:
    """What `ros2 bag info` prints: files, size, storage, distro, duration, start and end, and
    messages per topic with type and serialization format; after it, a warning for each count
    metadata.yaml gives that its storage files do not hold."""
    reader = open_reader(path)
    try:
        mismatches = count_mismatches(reader)
        bag = Path(path)
        meta_path = bag / "metadata.yaml"
        meta = yaml.safe_load(meta_path.read_text())["rosbag2_bagfile_information"] if meta_path.is_file() else {}
        files = storage_files(bag)
        count = reader.message_count
        start, end = (reader.start_time, reader.end_time - 1) if count else (0, 0)  # rosbags: end is exclusive
        width = max((len(c.topic) for c in reader.connections), default=0)
        topics = [f"Topic: {c.topic:<{width}} | Type: {c.msgtype} | Count: {c.msgcount} | "
                  f"Serialization Format: {getattr(c.ext, 'serialization_format', 'cdr')}"
                  for c in sorted(reader.connections, key=lambda c: c.topic)]
    finally:
        reader.close()
    lines = [("Files", "\n".join(f"{' ' * 19}{f.name}" for f in files).lstrip()),
             ("Bag size", _size(sum(f.stat().st_size for f in files))),
             ("Storage id", meta.get("storage_identifier", files[0].suffix.lstrip(".") if files else "")),
             ("ROS Distro", meta.get("ros_distro", "unknown")),
             ("Duration", f"{(end - start) / NS:.9f}s"), ("Start", _stamp(start)), ("End", _stamp(end)),
             ("Messages", str(count)),
             ("Topic information", f"\n{' ' * 19}".join(topics))]
    warnings = [f"Warning: metadata.yaml disagrees with the storage: {m}" for m in mismatches]
    return "\n".join([*(f"{label + ':':<19}{value}" for label, value in lines), *warnings])


# --- QoS: as offered at recording (rclpy, from the graph) -> in the bag (rosbags) -> at play ---

def _qos_time(duration) -> QosTime:
    return QosTime(*divmod(duration.nanoseconds, NS))


def offered_qos(profile) -> Qos:
    """A publisher's rclpy QoSProfile (from the graph) as rosbags writes it in the bag."""
    return Qos(QosHistory(profile.history.value), profile.depth, QosReliability(profile.reliability.value),
               QosDurability(profile.durability.value), _qos_time(profile.deadline), _qos_time(profile.lifespan),
               QosLiveliness(profile.liveliness.value), _qos_time(profile.liveliness_lease_duration), False)


def playback_qos(topic: str, offered: list):
    """The QoS to republish topic with: what its publishers offered at recording, as rosbag2 play
    adapts it (reliable and transient-local only if every publisher was); a bag without it (kb_run's)
    gets the suite's own (the loop's LOOP_QOS, rclpy's parameter-events profile), else rclpy's default."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_parameter_events

    from kb_common.qos import LOOP_DEPTH, LOOP_QOS

    if not offered:
        if topic in {t for t, _ in loop_topics()}:
            return LOOP_QOS
        return qos_profile_parameter_events if topic == PARAMETER_EVENTS else QoSProfile(depth=10)
    reliable = all(q.reliability == QosReliability.RELIABLE for q in offered)
    latched = all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offered)
    depth = max(q.depth for q in offered) or (LOOP_DEPTH if latched else 10)  # the graph reports depth 0
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
