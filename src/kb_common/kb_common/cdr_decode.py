"""CDR decode of the loop's message types (kb_common.cdr has the format and the encoders).

``decode(msgtype, data)`` returns small slotted objects with the attribute structure of the rclpy
messages (``m.header.stamp.sec``, ``m.wrench.force.x``, ``m.name``, ...); a Point is a Vector3
here. Malformed data raises CdrError. ``stamp_ns(data)`` reads only the header stamp, for the
recorder's log time and the analysis's fast path.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

from kb_common.cdr import ENCAPSULATION, NS, STAMP, U32, CdrError

# ---- message objects (attribute structure of the rclpy messages) ----

@dataclass(slots=True)
class Time:
    sec: int
    nanosec: int


@dataclass(slots=True)
class Header:
    stamp: Time
    frame_id: str


@dataclass(slots=True)
class Vector3:
    x: float
    y: float
    z: float


@dataclass(slots=True)
class Quaternion:
    x: float
    y: float
    z: float
    w: float


@dataclass(slots=True)
class Wrench:
    force: Vector3
    torque: Vector3


@dataclass(slots=True)
class Pose:
    position: Vector3
    orientation: Quaternion


@dataclass(slots=True)
class Twist:
    linear: Vector3
    angular: Vector3


@dataclass(slots=True)
class Accel:
    linear: Vector3
    angular: Vector3


@dataclass(slots=True)
class WrenchStamped:
    header: Header
    wrench: Wrench


@dataclass(slots=True)
class PoseStamped:
    header: Header
    pose: Pose


@dataclass(slots=True)
class TwistStamped:
    header: Header
    twist: Twist


@dataclass(slots=True)
class AccelStamped:
    header: Header
    accel: Accel


@dataclass(slots=True)
class JointState:
    header: Header
    name: list
    position: list
    velocity: list
    effort: list


@dataclass(slots=True)
class Clock:
    clock: Time


@dataclass(slots=True)
class MultiArrayDimension:
    label: str
    size: int
    stride: int


@dataclass(slots=True)
class MultiArrayLayout:
    dim: list
    data_offset: int


@dataclass(slots=True)
class Float64MultiArray:
    layout: MultiArrayLayout
    data: list


def _read_string(body, off: int):
    (n,) = U32.unpack_from(body, off)
    end = off + 4 + n
    if n == 0 or end > len(body):
        raise CdrError(f"string length {n} at body offset {off} does not fit the {len(body)}-byte body")
    if body[end - 1] != 0:
        raise CdrError(f"string of length {n} at body offset {off} is not NUL-terminated")
    return str(body[off + 4:end - 1], "utf-8"), end


def _read_count(body, off: int, min_size: int):
    (n,) = U32.unpack_from(body, off)
    if n * min_size > len(body) - off - 4:
        raise CdrError(f"sequence count {n} at body offset {off} needs at least {n * min_size} bytes, "
                       f"only {len(body) - off - 4} are left")
    return n, off + 4


def _read_float64_seq(body, off: int):
    n, off = _read_count(body, off, 8)
    if not n:
        return [], off
    off += -off % 8
    return list(struct.unpack_from(f"<{n}d", body, off)), off + 8 * n


def _read_header(body):
    sec, nsec = STAMP.unpack_from(body, 0)
    frame_id, off = _read_string(body, 8)
    return Header(Time(sec, nsec), frame_id), off


_D6 = struct.Struct("<6d")
_D7 = struct.Struct("<7d")


def _read_six(body):
    header, off = _read_header(body)
    a, b, c, d, e, f = _D6.unpack_from(body, off + -off % 8)
    return header, Vector3(a, b, c), Vector3(d, e, f)


def _wrench(body):
    header, force, torque = _read_six(body)
    return WrenchStamped(header, Wrench(force, torque))


def _twist(body):
    header, linear, angular = _read_six(body)
    return TwistStamped(header, Twist(linear, angular))


def _accel(body):
    header, linear, angular = _read_six(body)
    return AccelStamped(header, Accel(linear, angular))


def _pose(body):
    header, off = _read_header(body)
    x, y, z, qx, qy, qz, qw = _D7.unpack_from(body, off + -off % 8)
    return PoseStamped(header, Pose(Vector3(x, y, z), Quaternion(qx, qy, qz, qw)))


class _Names:
    """The frame_id and joint names of the last joint state decoded, with their bytes: a driver sends
    the same ones every period, and bytes equal to the last ones decode to the same strings."""
    data, frame_id, names, end = None, "", (), 0


def _joint_names(body):
    """(header, names, offset after them) of a joint state body, the names' strings reused when
    their bytes are the last message's."""
    last = _Names
    stamp = Time(*STAMP.unpack_from(body, 0))
    if body[8:last.end] == last.data:
        return Header(stamp, last.frame_id), list(last.names), last.end
    header, off = _read_header(body)
    off += -off % 4
    n, off = _read_count(body, off, 5)
    names = []
    for _ in range(n):
        name, off = _read_string(body, off + -off % 4)
        names.append(name)
    last.data, last.frame_id, last.names, last.end = body[8:off], header.frame_id, tuple(names), off
    return header, names, off


def _joint_state(body):
    header, names, off = _joint_names(body)
    seqs = []
    for _ in range(3):
        values, off = _read_float64_seq(body, off + -off % 4)
        seqs.append(values)
    return JointState(header, names, *seqs)


def _clock(body):
    return Clock(Time(*STAMP.unpack_from(body, 0)))


def _float64_array(body):
    n, off = _read_count(body, 0, 16)
    dims = []
    for _ in range(n):
        label, off = _read_string(body, off + -off % 4)
        off += -off % 4
        size, stride = struct.unpack_from("<II", body, off)
        dims.append(MultiArrayDimension(label, size, stride))
        off += 8
    (data_offset,) = U32.unpack_from(body, off)
    data, _ = _read_float64_seq(body, off + 4)
    return Float64MultiArray(MultiArrayLayout(dims, data_offset), data)


def _checked(msgtype: str, read):
    def decode_one(data):
        if data[:4] != ENCAPSULATION:
            raise CdrError(f"{msgtype}: encapsulation header {bytes(data[:4])!r}, expected {ENCAPSULATION!r} "
                           "(CDR little endian)")
        try:
            return read(data[4:])
        except (struct.error, UnicodeDecodeError) as e:
            raise CdrError(f"{msgtype}: truncated or malformed CDR ({len(data)} bytes): {e}") from e
        except CdrError as e:
            raise CdrError(f"{msgtype}: {e}") from None
    return decode_one


_DECODERS = {t: _checked(t, r) for t, r in {
    "geometry_msgs/msg/WrenchStamped": _wrench,
    "geometry_msgs/msg/PoseStamped": _pose,
    "geometry_msgs/msg/TwistStamped": _twist,
    "geometry_msgs/msg/AccelStamped": _accel,
    "sensor_msgs/msg/JointState": _joint_state,
    "rosgraph_msgs/msg/Clock": _clock,
    "std_msgs/msg/Float64MultiArray": _float64_array,
}.items()}


# A stamped message's bytes up to the end of its header stamp: encapsulation header, int32 sec, uint32 nanosec
STAMPED_MIN = len(ENCAPSULATION) + STAMP.size
_STAMPS = {True: STAMP, False: struct.Struct(">iI")}  # little endian (CDR_LE, what ROS 2 sends here), big


def stamp_ns(data, little: bool = True) -> int:
    """The header stamp (ns) of a serialized stamped message: its body, after the 4-byte
    encapsulation header, starts with builtin_interfaces/Time. Data shorter than STAMPED_MIN raise
    struct.error; what a short message is, the caller says."""
    sec, nanosec = _STAMPS[little].unpack_from(data, len(ENCAPSULATION))
    return sec * NS + nanosec


def decoder(msgtype: str):
    """The decode function (bytes -> message object) for a rosbags-style type name."""
    try:
        return _DECODERS[msgtype]
    except KeyError:
        raise CdrError(f"no CDR decoder for {msgtype!r}; known: {', '.join(_DECODERS)}") from None


def decode(msgtype: str, data: bytes):
    """Bytes (encapsulation header + body) -> message object of the rosbags-style type name."""
    return decoder(msgtype)(data)
