"""kb_common.cdr against the two other CDR implementations at hand: rclpy (Fast CDR) and rosbags.

Byte comparison with rclpy: CDR leaves the alignment gaps undefined, and rclpy's serializer leaves
there (and in the trailing bytes of its buffer, which is sized by an upper-bound estimate of the
serialized length: up to 12 extra bytes for a JointState) whatever was in memory. So our bytes must
equal rclpy's at every non-gap position of an independent layout (`reference` below), be zero in
the gaps, and rclpy's may only add trailing bytes; rosbags zero-fills gaps and must match exactly.
"""
from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from builtin_interfaces.msg import Time as RTime
from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped, WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from kb_common import cdr, cdr_decode
from kb_common.cdr import CdrError

pytestmark = pytest.mark.unit

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types
NS = 1_000_000_000
WRENCH, POSE, TWIST, ACCEL = (f"geometry_msgs/msg/{n}" for n in ("WrenchStamped", "PoseStamped", "TwistStamped",
                                                                  "AccelStamped"))
JOINTS, CLOCK, ARRAY = "sensor_msgs/msg/JointState", "rosgraph_msgs/msg/Clock", "std_msgs/msg/Float64MultiArray"

# ---- the same message built three ways from the encoder's arguments ----

ENCODE = {WRENCH: cdr.wrench, POSE: cdr.pose, TWIST: cdr.twist, ACCEL: cdr.accel, JOINTS: cdr.joint_state,
          CLOCK: cdr.clock, ARRAY: cdr.float64_array}
RCLPY_TYPE = {WRENCH: WrenchStamped, POSE: PoseStamped, TWIST: TwistStamped, ACCEL: AccelStamped, JOINTS: JointState,
              CLOCK: Clock, ARRAY: Float64MultiArray}
PAIRS = {WRENCH: ("wrench", "force", "torque"), TWIST: ("twist", "linear", "angular"),
         ACCEL: ("accel", "linear", "angular")}


def _set3(v, a):
    v.x, v.y, v.z = (float(c) for c in a)


def rclpy_msg(msgtype, args):
    msg = RCLPY_TYPE[msgtype]()
    if msgtype == CLOCK:
        msg.clock.sec, msg.clock.nanosec = divmod(args[0], NS)
        return msg
    if msgtype == ARRAY:
        msg.data = [float(v) for v in args[0]]
        return msg
    ns, frame_id, *rest = args
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, NS)
    msg.header.frame_id = frame_id
    if msgtype == POSE:
        _set3(msg.pose.position, rest[0])
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = (float(c) for c in rest[1])
    elif msgtype == JOINTS:
        msg.name = list(rest[0])
        msg.position, msg.velocity = [float(v) for v in rest[1]], [float(v) for v in rest[2]]
    else:
        body, first, second = PAIRS[msgtype]
        _set3(getattr(getattr(msg, body), first), rest[0])
        _set3(getattr(getattr(msg, body), second), rest[1])
    return msg


def _rb_time(ns):
    sec, nanosec = divmod(ns, NS)
    return T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def _rb_vec(cls, a):
    return T[cls](*(float(c) for c in a))


def rosbags_msg(msgtype, args):
    if msgtype == CLOCK:
        return T[CLOCK](clock=_rb_time(args[0]))
    if msgtype == ARRAY:
        layout = T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
        return T[ARRAY](layout=layout, data=np.array(args[0], dtype=np.float64))
    ns, frame_id, *rest = args
    header = T["std_msgs/msg/Header"](stamp=_rb_time(ns), frame_id=frame_id)
    if msgtype == POSE:
        pose = T["geometry_msgs/msg/Pose"](position=_rb_vec("geometry_msgs/msg/Point", rest[0]),
                                          orientation=_rb_vec("geometry_msgs/msg/Quaternion", rest[1]))
        return T[POSE](header=header, pose=pose)
    if msgtype == JOINTS:
        f64 = lambda v: np.array(v, dtype=np.float64)  # noqa: E731
        return T[JOINTS](header=header, name=list(rest[0]), position=f64(rest[1]), velocity=f64(rest[2]),
                         effort=f64([]))
    body, first, second = PAIRS[msgtype]
    inner = T[f"geometry_msgs/msg/{body.capitalize()}"](**{first: _rb_vec("geometry_msgs/msg/Vector3", rest[0]),
                                                          second: _rb_vec("geometry_msgs/msg/Vector3", rest[1])})
    return T[msgtype](header=header, **{body: inner})


# ---- wire-order fields of any of the three message objects (same attribute structure) ----

def _header(m):
    return [("i32", m.header.stamp.sec), ("u32", m.header.stamp.nanosec), ("str", m.header.frame_id)]


def _f64s(*vectors):
    return [("f64", getattr(v, a)) for v in vectors for a in "xyzw" if hasattr(v, a)]


def fields(msgtype, m):
    if msgtype == CLOCK:
        return [("i32", m.clock.sec), ("u32", m.clock.nanosec)]
    if msgtype == ARRAY:
        dims = [t for d in m.layout.dim for t in (("str", d.label), ("u32", d.size), ("u32", d.stride))]
        return [("u32", len(m.layout.dim)), *dims, ("u32", m.layout.data_offset), ("f64seq", list(m.data))]
    if msgtype == POSE:
        return _header(m) + _f64s(m.pose.position, m.pose.orientation)
    if msgtype == JOINTS:
        return _header(m) + [("strseq", list(m.name))] + [("f64seq", list(getattr(m, a)))
                                                         for a in ("position", "velocity", "effort")]
    body, first, second = PAIRS[msgtype]
    inner = getattr(m, body)
    return _header(m) + _f64s(getattr(inner, first), getattr(inner, second))


def bits(fs):
    """Fields with every float as its IEEE bits: equal means bit-exact, and NaN equals the same NaN."""
    def b(v):
        return struct.pack("<d", v) if isinstance(v, float) else v
    return [(k, [b(x) for x in v] if isinstance(v, list) else b(v)) for k, v in fs]


def reference(fs):
    """(body bytes with zero gaps, per-byte is-gap flags), written field by field from the CDR rules."""
    out, gap = bytearray(), []

    def put(align, raw):
        pad = -len(out) % align
        out.extend(bytes(pad) + raw)
        gap.extend([True] * pad + [False] * len(raw))

    def string(s):
        raw = s.encode() + b"\0"
        put(4, struct.pack("<I", len(raw)))
        put(1, raw)

    for kind, v in fs:
        if kind == "str":
            string(v)
        elif kind == "strseq":
            put(4, struct.pack("<I", len(v)))
            for s in v:
                string(s)
        elif kind == "f64seq":
            put(4, struct.pack("<I", len(v)))
            if v:
                put(8, struct.pack(f"<{len(v)}d", *v))
        else:
            put({"i32": 4, "u32": 4, "f64": 8}[kind], struct.pack({"i32": "<i", "u32": "<I", "f64": "<d"}[kind], v))
    return bytes(out), gap


# ---- the cases ----

NS_VALUES = [0, 1_500_000_001, 1_700_000_000 * NS + 123_456_789, 2**31 * NS - 1, -1]
FRAMES = ["abcdefgh"[:n] for n in range(9)] + ["tool_ü"]
VALUES = [(1.0, -2.5, 3.25), (-1e300, 1.7976931348623157e308, -5e-324), (0.0, -0.0, 123456.789)]


def _cases():
    for i, frame in enumerate(FRAMES):
        ns = NS_VALUES[i % len(NS_VALUES)]
        a, b = VALUES[i % 3], VALUES[(i + 1) % 3]
        yield WRENCH, (ns, frame, a, b)
        yield TWIST, (ns, frame, np.array(b), a)
        yield ACCEL, (ns, frame, a, np.array(b))
        yield POSE, (ns, frame, np.array(a), (0.1, -0.2, 0.3, 0.9273618495495703))
        for n in range(4):
            names = [f"joint_{'x' * k}" for k in range(n)]
            yield JOINTS, (ns, frame, names, [v * 1.5 for v in a][:n], np.array(b)[:(n + i) % 4])
    for ns in NS_VALUES:
        yield CLOCK, (ns,)
    for n in range(5):
        yield ARRAY, (np.linspace(-1e9, 1e9, n),)


CASES = list(_cases())
IDS = [f"{t.rsplit('/', 1)[1]}-{i}" for i, (t, _) in enumerate(CASES)]


@pytest.mark.parametrize("msgtype,args", CASES, ids=IDS)
def test_bytes_match_rclpy(msgtype, args):
    ours = ENCODE[msgtype](*args)
    msg = rclpy_msg(msgtype, args)
    theirs = serialize_message(msg)
    expected = fields(msgtype, msg)
    body, gap = reference(expected)
    assert ours[:4] == b"\x00\x01\x00\x00" == theirs[:4]
    assert ours[4:] == body
    assert len(theirs) >= len(ours)  # rclpy may add trailing bytes (see the module docstring)
    for i, (a, b) in enumerate(zip(ours[4:], theirs[4:])):
        assert a == b or (gap[i] and a == 0), f"byte {i} of the body: ours {a:#04x}, rclpy {b:#04x}"
    assert bits(fields(msgtype, deserialize_message(ours, RCLPY_TYPE[msgtype]))) == bits(expected)


@pytest.mark.parametrize("msgtype,args", CASES, ids=IDS)
def test_bytes_match_rosbags(msgtype, args):
    ours = ENCODE[msgtype](*args)
    expected = bits(fields(msgtype, rclpy_msg(msgtype, args)))
    assert bits(fields(msgtype, TS.deserialize_cdr(ours, msgtype))) == expected
    assert bytes(TS.serialize_cdr(rosbags_msg(msgtype, args), msgtype)) == ours


@pytest.mark.parametrize("msgtype,args", CASES, ids=IDS)
def test_decode_ours_and_rclpys(msgtype, args):
    msg = rclpy_msg(msgtype, args)
    expected = bits(fields(msgtype, msg))
    assert bits(fields(msgtype, cdr_decode.decode(msgtype, ENCODE[msgtype](*args)))) == expected
    assert bits(fields(msgtype, cdr_decode.decoder(msgtype)(serialize_message(msg)))) == expected


def test_decoded_attributes_read_like_rclpy():
    m = cdr_decode.decode(WRENCH, cdr.wrench(3 * NS + 7, "tool", np.array([1.0, 2.0, 3.0]), (4.0, 5.0, 6.0)))
    assert (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id) == (3, 7, "tool")
    assert (m.wrench.force.x, m.wrench.force.y, m.wrench.force.z) == (1.0, 2.0, 3.0)
    assert (m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z) == (4.0, 5.0, 6.0)
    p = cdr_decode.decode(POSE, cdr.pose(0, "w", (1, 2, 3)))
    assert (p.pose.position.z, p.pose.orientation.x, p.pose.orientation.w) == (3.0, 0.0, 1.0)
    j = cdr_decode.decode(JOINTS, cdr.joint_state(NS, "", ["a", "bc"], (1.0, 2.0), np.array([3.0, 4.0])))
    assert (j.name, list(j.position), list(j.velocity), list(j.effort)) == (["a", "bc"], [1.0, 2.0], [3.0, 4.0], [])
    c = cdr_decode.decode(CLOCK, cdr.clock(2 * NS + 1))
    assert (c.clock.sec, c.clock.nanosec) == (2, 1)
    assert list(cdr_decode.decode(ARRAY, cdr.float64_array(np.array([0.5, -1.0]))).data) == [0.5, -1.0]
    with pytest.raises(AttributeError):  # slotted objects
        m.header.bogus = 1


def test_nan_and_inf_round_trip():
    nan, inf = float("nan"), float("inf")
    m = cdr_decode.decode(TWIST, cdr.twist(1, "x", (nan, inf, -inf), np.array([nan, 0.0, 1.0])))
    assert math.isnan(m.twist.linear.x) and m.twist.linear.y == inf and m.twist.linear.z == -inf
    assert math.isnan(m.twist.angular.x) and isinstance(m.twist.angular.x, float)
    j = cdr_decode.decode(JOINTS, cdr.joint_state(0, "", ["a", "b"], [nan, inf], [-inf, nan]))
    assert math.isnan(j.position[0]) and j.position[1] == inf and j.velocity[0] == -inf and math.isnan(j.velocity[1])
    r = deserialize_message(cdr.float64_array([nan, -inf]), Float64MultiArray)
    assert math.isnan(r.data[0]) and r.data[1] == -inf


def test_multi_array_with_dims_from_rclpy():
    from std_msgs.msg import MultiArrayDimension
    msg = Float64MultiArray(data=[1.0, 2.0, 3.0, 4.0])
    msg.layout.dim = [MultiArrayDimension(label="rows", size=2, stride=4), MultiArrayDimension(label="c", size=2,
                                                                                                stride=2)]
    msg.layout.data_offset = 1
    assert bits(fields(ARRAY, cdr_decode.decode(ARRAY, serialize_message(msg)))) == bits(fields(ARRAY, msg))


# ---- malformed input ----

WRENCH_BYTES = cdr.wrench(5 * NS + 3, "tool_frame", (1.0, 2.0, 3.0), (4.0, 5.0, 6.0))
JOINT_BYTES = cdr.joint_state(5 * NS + 3, "base", ["j1", "joint_2", "j3"], [0.1, 0.2, 0.3], [1.0, 2.0, 3.0])


@pytest.mark.parametrize("msgtype,data", [(WRENCH, WRENCH_BYTES), (JOINTS, JOINT_BYTES)], ids=["wrench", "joints"])
def test_every_truncation_raises(msgtype, data):
    decode = cdr_decode.decoder(msgtype)
    decode(data)
    for n in range(len(data)):
        with pytest.raises(CdrError):
            decode(data[:n])


@pytest.mark.parametrize("header", [b"\x00\x00\x00\x00", b"\x01\x00\x00\x00", b"\x00\x03\x00\x00", b"\x00\x01"])
def test_bad_encapsulation_raises(header):
    with pytest.raises(CdrError, match="encapsulation"):
        cdr_decode.decode(WRENCH, header + WRENCH_BYTES[4:])


def _patch_u32(data, body_offset, value):
    i = 4 + body_offset
    return data[:i] + struct.pack("<I", value) + data[i + 4:]


def test_length_fields_past_the_end_raise():
    frame_len_at, name_count_at, position_count_at = 8, 20, 52  # body offsets in JOINT_BYTES (frame "base")
    assert struct.unpack_from("<I", JOINT_BYTES, 4 + name_count_at) == (3,)
    assert struct.unpack_from("<I", JOINT_BYTES, 4 + position_count_at) == (3,)
    for value in (4 * 10**8, 2**32 - 1):
        with pytest.raises(CdrError, match="count"):
            cdr_decode.decode(JOINTS, _patch_u32(JOINT_BYTES, name_count_at, value))
    with pytest.raises(CdrError):
        cdr_decode.decode(JOINTS, _patch_u32(JOINT_BYTES, name_count_at, 4))  # a fourth name that is not there
    with pytest.raises(CdrError, match="count"):
        cdr_decode.decode(JOINTS, _patch_u32(JOINT_BYTES, position_count_at, 2**31))
    for value in (0, 200, 2**32 - 1):
        with pytest.raises(CdrError, match="string"):
            cdr_decode.decode(WRENCH, _patch_u32(WRENCH_BYTES, frame_len_at, value))
    nul_at = 4 + 12 + len("tool_frame")
    with pytest.raises(CdrError, match="NUL"):
        cdr_decode.decode(WRENCH, WRENCH_BYTES[:nul_at] + b"x" + WRENCH_BYTES[nul_at + 1:])


def test_bad_utf8_and_unknown_type_raise():
    i = 4 + 12
    with pytest.raises(CdrError):
        cdr_decode.decode(WRENCH, WRENCH_BYTES[:i] + b"\xff" + WRENCH_BYTES[i + 1:])
    with pytest.raises(CdrError, match="no CDR decoder"):
        cdr_decode.decoder("std_msgs/msg/String")
    assert issubclass(CdrError, ValueError)


def test_stamp_ns_of_every_stamped_type_in_either_byte_order():
    for msgtype, args in CASES:
        if msgtype != ARRAY:
            big = bytes(TS.serialize_cdr(rosbags_msg(msgtype, args), msgtype, little_endian=False))
            assert cdr_decode.stamp_ns(ENCODE[msgtype](*args)) == args[0] == cdr_decode.stamp_ns(big, little=False)
    with pytest.raises(struct.error):  # the caller says what a short message is
        cdr_decode.stamp_ns(WRENCH_BYTES[:cdr_decode.STAMPED_MIN - 1])
