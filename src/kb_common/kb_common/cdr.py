"""CDR encode/decode of the few message types on the 1 kHz loop, in pure Python (struct; no rclpy import).

rclpy builds a Python message object field by field, checks every assignment and converts the whole
object to C before serializing it (and back after taking one): tens of microseconds per message, most
of the loop's budget at 1 kHz. The loop instead publishes pre-serialized bytes with
``Publisher.publish(bytes)`` and takes them with ``raw=True``; this module makes and reads those bytes
in a few microseconds.

The format is what ROS 2 / Fast DDS put on the wire: the encapsulation header b"\\x00\\x01\\x00\\x00"
(CDR, little endian; XCDR1) then the body. Alignment rule (OMG CORBA 3.0 §15.3.1.1, used by DDS-XTypes
1.3 §7.4.3 for XCDR1): a primitive of n bytes (1, 2, 4, 8) starts at an offset that is a multiple of n,
counted from the first byte after the encapsulation header, with the minimal gap before it. A string
is a uint32 length (including the NUL), the bytes and the NUL; a sequence is a uint32 count then its
elements, and an empty sequence adds no alignment gap. Gaps are written as zeros here (the spec leaves
them undefined, and rclpy's serializer leaves whatever was in its buffer).

Encoders take the header stamp as integer nanoseconds and return bytes. ``decode(msgtype, data)``
returns small slotted objects with the attribute structure of the rclpy messages (``m.header.stamp.sec``,
``m.wrench.force.x``, ``m.name``, ...); a Point is a Vector3 here. Malformed data raises CdrError.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass
from functools import lru_cache

NS = 1_000_000_000
ENCAPSULATION = b"\x00\x01\x00\x00"
_ZERO3 = (0.0, 0.0, 0.0)
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_EMPTY_SEQ = _U32.pack(0)


class CdrError(ValueError):
    """The bytes are not a CDR serialization of the expected message type."""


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


# ---- encoders ----

def _string(s: str, offset: int, align: int) -> bytes:
    """A CDR string at the 4-aligned body offset, with the gap that aligns the next field (align)."""
    b = s.encode() + b"\0"
    return _U32.pack(len(b)) + b + bytes(-(offset + 4 + len(b)) % align)


@lru_cache(maxsize=128)
def _stamped(frame_id: str, body: str):
    """(pack, frame block): pack(encapsulation, sec, nanosec, frame block, *doubles) for this frame_id."""
    block = _string(frame_id, 8, 8)
    return struct.Struct(f"<4siI{len(block)}s{body}").pack, block


def _six(ns, frame_id, a, b) -> bytes:
    pack, block = _stamped(frame_id, "6d")
    sec, nsec = divmod(ns, NS)
    return pack(ENCAPSULATION, sec, nsec, block, float(a[0]), float(a[1]), float(a[2]),
                float(b[0]), float(b[1]), float(b[2]))


def wrench(ns: int, frame_id: str, force, torque=_ZERO3) -> bytes:
    """geometry_msgs/msg/WrenchStamped."""
    return _six(ns, frame_id, force, torque)


def twist(ns: int, frame_id: str, linear, angular=_ZERO3) -> bytes:
    """geometry_msgs/msg/TwistStamped."""
    return _six(ns, frame_id, linear, angular)


def accel(ns: int, frame_id: str, linear, angular=_ZERO3) -> bytes:
    """geometry_msgs/msg/AccelStamped."""
    return _six(ns, frame_id, linear, angular)


def pose(ns: int, frame_id: str, p, quat_xyzw=(0.0, 0.0, 0.0, 1.0)) -> bytes:
    """geometry_msgs/msg/PoseStamped."""
    pack, block = _stamped(frame_id, "7d")
    sec, nsec = divmod(ns, NS)
    q = quat_xyzw
    return pack(ENCAPSULATION, sec, nsec, block, float(p[0]), float(p[1]), float(p[2]),
                float(q[0]), float(q[1]), float(q[2]), float(q[3]))


@lru_cache(maxsize=128)
def _joint_state_prefix(frame_id: str, names: tuple) -> bytes:
    """frame_id and name[] of a JointState, from body offset 8 (after the stamp)."""
    parts = [_string(frame_id, 8, 4), _U32.pack(len(names))]
    offset = 8 + len(parts[0]) + 4
    for n in names:
        parts.append(_string(n, offset, 4))
        offset += len(parts[-1])
    return b"".join(parts)


def _float64_seq(values, offset: int) -> bytes:
    """A float64[] at the 4-aligned body offset."""
    n = len(values)
    if not n:
        return _EMPTY_SEQ
    return struct.pack(f"<I{-(offset + 4) % 8}x{n}d", n, *map(float, values))


def joint_state(ns: int, frame_id: str, names, position, velocity) -> bytes:
    """sensor_msgs/msg/JointState with an empty effort."""
    prefix = _joint_state_prefix(frame_id, tuple(names))
    pos = _float64_seq(position, 8 + len(prefix))
    vel = _float64_seq(velocity, 8 + len(prefix) + len(pos))
    return b"".join((ENCAPSULATION, _STAMP.pack(*divmod(ns, NS)), prefix, pos, vel, _EMPTY_SEQ))


def clock(ns: int) -> bytes:
    """rosgraph_msgs/msg/Clock."""
    return ENCAPSULATION + _STAMP.pack(*divmod(ns, NS))


def float64_array(values) -> bytes:
    """std_msgs/msg/Float64MultiArray with an empty layout (no dims, data_offset 0)."""
    return ENCAPSULATION + _U32.pack(0) + _U32.pack(0) + _float64_seq(values, 8)


# ---- decoders ----
# Readers take the body (the bytes after the encapsulation header) and a body offset, and return
# (value, next body offset).

def _read_string(body, off: int):
    (n,) = _U32.unpack_from(body, off)
    end = off + 4 + n
    if n == 0 or end > len(body):
        raise CdrError(f"string length {n} at body offset {off} does not fit the {len(body)}-byte body")
    if body[end - 1] != 0:
        raise CdrError(f"string of length {n} at body offset {off} is not NUL-terminated")
    return str(body[off + 4:end - 1], "utf-8"), end


def _read_count(body, off: int, min_size: int):
    (n,) = _U32.unpack_from(body, off)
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
    sec, nsec = _STAMP.unpack_from(body, 0)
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


def _joint_state(body):
    header, off = _read_header(body)
    off += -off % 4
    n, off = _read_count(body, off, 5)
    names = []
    for _ in range(n):
        name, off = _read_string(body, off + -off % 4)
        names.append(name)
    seqs = []
    for _ in range(3):
        values, off = _read_float64_seq(body, off + -off % 4)
        seqs.append(values)
    return JointState(header, names, *seqs)


def _clock(body):
    return Clock(Time(*_STAMP.unpack_from(body, 0)))


def _float64_array(body):
    n, off = _read_count(body, 0, 16)
    dims = []
    for _ in range(n):
        label, off = _read_string(body, off + -off % 4)
        off += -off % 4
        size, stride = struct.unpack_from("<II", body, off)
        dims.append(MultiArrayDimension(label, size, stride))
        off += 8
    (data_offset,) = _U32.unpack_from(body, off)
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


def decoder(msgtype: str):
    """The decode function (bytes -> message object) for a rosbags-style type name."""
    try:
        return _DECODERS[msgtype]
    except KeyError:
        raise CdrError(f"no CDR decoder for {msgtype!r}; known: {', '.join(_DECODERS)}") from None


def decode(msgtype: str, data: bytes):
    """Bytes (encapsulation header + body) -> message object of the rosbags-style type name."""
    return decoder(msgtype)(data)
