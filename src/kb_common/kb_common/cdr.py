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

Encoders take the header stamp as integer nanoseconds and return bytes; kb_common.cdr_decode reads
them back.
"""
from __future__ import annotations

import struct
from functools import lru_cache

NS = 1_000_000_000
ENCAPSULATION = b"\x00\x01\x00\x00"
_ZERO3 = (0.0, 0.0, 0.0)
U32 = struct.Struct("<I")
STAMP = struct.Struct("<iI")
_EMPTY_SEQ = U32.pack(0)


class CdrError(ValueError):
    """The bytes are not a CDR serialization of the expected message type."""


# ---- encoders ----

def _string(s: str, offset: int, align: int) -> bytes:
    """A CDR string at the 4-aligned body offset, with the gap that aligns the next field (align)."""
    b = s.encode() + b"\0"
    return U32.pack(len(b)) + b + bytes(-(offset + 4 + len(b)) % align)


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
    parts = [_string(frame_id, 8, 4), U32.pack(len(names))]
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
    return b"".join((ENCAPSULATION, STAMP.pack(*divmod(ns, NS)), prefix, pos, vel, _EMPTY_SEQ))


def clock(ns: int) -> bytes:
    """rosgraph_msgs/msg/Clock."""
    return ENCAPSULATION + STAMP.pack(*divmod(ns, NS))


def float64_array(values) -> bytes:
    """std_msgs/msg/Float64MultiArray with an empty layout (no dims, data_offset 0)."""
    return ENCAPSULATION + U32.pack(0) + U32.pack(0) + _float64_seq(values, 8)


# ---- decoders ----
# Readers take the body (the bytes after the encapsulation header) and a body offset, and return
# (value, next body offset).
