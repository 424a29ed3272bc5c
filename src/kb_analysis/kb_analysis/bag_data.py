"""What a bag of the suite holds once read: the topic roles and their specs, the series, the safe
stop, the run's parameters (BagData), and how a loop message and a controller status are
interpreted (no rclpy; kb_analysis.reading reads the bag into these)."""

from __future__ import annotations

import dataclasses
import math
import struct
from pathlib import Path
from typing import Any

import numpy as np

from kb_common import topics
from kb_common.cdr_decode import stamp_ns
from kb_common.safe_stop import PREFIX as SAFE_STOP_PREFIX, parse_safe_stop
from .safety_findings import DiagnosticFindings


class BagError(Exception):
    """Any problem with the input bag or the command line, with a user-facing message."""


@dataclasses.dataclass(frozen=True)
class TopicSpec:
    """What one role of the analysis expects: default topic name, message type, whether needed."""

    role: str
    topic: str
    msgtype: str
    required: bool = False
    purpose: str = ""
    lenient: bool = False   # a wrong type is a note (the role is skipped), not an error


# Roles read from the bag. Only the force topics are required: every other figure or metric is
# skipped (and the report says so) when its topic is absent.
TOPIC_SPECS: tuple[TopicSpec, ...] = (
    TopicSpec("contact_wrench", topics.CONTACT_WRENCH, "geometry_msgs/msg/WrenchStamped",
              True, "true contact force Fe (force error, Fig. 6/7)"),
    TopicSpec("force_reference", topics.REFERENCE, "geometry_msgs/msg/WrenchStamped",
              True, "desired force Fd (force error, Fig. 5-7)"),
    TopicSpec("tissue_pose", topics.TISSUE_POSE, "geometry_msgs/msg/PoseStamped",
              False, "tissue motion (Fig. 4)"),
    TopicSpec("parameter_estimates", topics.PARAMETER_ESTIMATES,
              "std_msgs/msg/Float64MultiArray", False, "parameter estimates (Fig. 8)"),
    TopicSpec("control_input", topics.CONTROL_INPUT,
              "geometry_msgs/msg/AccelStamped", False, "control input u (Fig. 9)"),
    TopicSpec("wrench_command", topics.WRENCH_COMMAND, "geometry_msgs/msg/WrenchStamped",
              False, "commanded wrench Fa (loop timing)"),
    TopicSpec("wrench_filtered", topics.WRENCH_FILTERED, "geometry_msgs/msg/WrenchStamped",
              False, "filtered measured force (loop timing)"),
    TopicSpec("ee_pose", topics.EE_POSE, "geometry_msgs/msg/PoseStamped",
              False, "tool-tip pose (loop timing)"),
    TopicSpec("parameter_events", topics.PARAMETER_EVENTS, "rcl_interfaces/msg/ParameterEvent",
              False, "parameter changes during the run (report)"),
    TopicSpec("diagnostics", topics.DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray",
              False, "the controller's safe stop (report, tracking metrics)", lenient=True),
)
EVENT_TYPE = "rcl_interfaces/msg/ParameterEvent"
DIAG_TYPE = "diagnostic_msgs/msg/DiagnosticArray"
NOT_SERIES = (EVENT_TYPE, DIAG_TYPE)        # roles read into BagData fields, not into a Series
CONTROLLER_STATUS = "adaptive_force_controller"
SPECS_BY_ROLE = {s.role: s for s in TOPIC_SPECS}

# Layout of the numeric columns extracted per message type.
FIELDS: dict[str, tuple[str, ...]] = {
    "geometry_msgs/msg/WrenchStamped": ("fx", "fy", "fz", "tx", "ty", "tz"),
    "geometry_msgs/msg/PoseStamped": ("px", "py", "pz", "qx", "qy", "qz", "qw"),
    "geometry_msgs/msg/AccelStamped": ("ax", "ay", "az", "alx", "aly", "alz"),
}


def normalize_type(msgtype: str) -> str:
    """'pkg/Type' and 'pkg/msg/Type' name the same ROS 2 message type."""
    parts = msgtype.split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return msgtype


@dataclasses.dataclass
class Series:
    """Samples of one topic.

    ``stamp_ns`` is ``header.stamp`` (for header-less messages: the paired stamp, see
    :func:`read_bag`), ``log_ns`` the bag's log time, ``values`` an (N, k) array whose columns are
    named by ``fields``.
    """

    topic: str
    msgtype: str
    stamp_ns: np.ndarray
    log_ns: np.ndarray
    values: np.ndarray
    fields: tuple[str, ...]
    time_source: str = "header.stamp"

    def __len__(self) -> int:
        return int(self.stamp_ns.shape[0])

    def col(self, name: str) -> np.ndarray:
        return self.values[:, self.fields.index(name)]


@dataclasses.dataclass(frozen=True)
class SafeStop:
    """The controller's safe stop, as its status on /diagnostics reports it.

    ``at_s`` is the stop's sim time as the controller gives it (to the ms), ``stamp_ns`` the same
    instant as a stamp: the status's header stamp when it is that time to the ms (the status the
    controller publishes at once when the stop latches), else ``at_s`` in ns. ``source`` says where
    the time came from: "status message" or "header stamp" (the message had no readable time).
    """

    at_s: float
    stamp_ns: int
    reason: str
    source: str = "status message"


@dataclasses.dataclass
class BagData:
    """Everything the analysis needs from one bag."""

    path: Path
    storage: str
    topics: dict[str, tuple[str, int]]          # topic -> (msgtype, message count)
    roles: dict[str, str]                       # role -> topic name used
    series: dict[str, Series]                   # role -> series (only present topics)
    missing: dict[str, str]                     # role -> topic name that was absent
    parameters: dict[str, dict[str, Any]] | None
    run: dict[str, Any] | None
    custom_data: dict[str, str]
    notes: list[str]
    t0_ns: int                                  # time origin of all plots (earliest stamp)
    parameter_changes: list[tuple[int, str, str, Any]] = dataclasses.field(default_factory=list)
    # (stamp_ns, node, parameter, new value) of every changed parameter in /parameter_events
    safe_stop: SafeStop | None = None           # from /diagnostics; None: none, or not recorded
    findings: DiagnosticFindings = dataclasses.field(default_factory=DiagnosticFindings)  # from /diagnostics

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def controller_label(self) -> str:
        """The run's controller (kb.run), else the bag's name."""
        return str((self.run or {}).get("controller") or self.name)

    def t(self, role: str) -> np.ndarray:
        """Stamps of a role in seconds relative to the bag's time origin."""
        return (self.series[role].stamp_ns - self.t0_ns) * 1e-9


def extract_values(msg: Any, msgtype: str) -> list[float]:
    if msgtype == "geometry_msgs/msg/WrenchStamped":
        f, t = msg.wrench.force, msg.wrench.torque
        return [f.x, f.y, f.z, t.x, t.y, t.z]
    if msgtype == "geometry_msgs/msg/PoseStamped":
        p, q = msg.pose.position, msg.pose.orientation
        return [p.x, p.y, p.z, q.x, q.y, q.z, q.w]
    if msgtype == "geometry_msgs/msg/AccelStamped":
        a, w = msg.accel.linear, msg.accel.angular
        return [a.x, a.y, a.z, w.x, w.y, w.z]
    raise AssertionError(msgtype)


_NDOUBLES = {"geometry_msgs/msg/WrenchStamped": 6, "geometry_msgs/msg/PoseStamped": 7,
             "geometry_msgs/msg/AccelStamped": 6}
_STRUCTS = {(n, e): struct.Struct(("<" if e else ">") + "d" * n)
            for n in set(_NDOUBLES.values()) for e in (True, False)}


def fast_decode_stamped(raw: bytes | memoryview, msgtype: str) -> tuple[int, list[float]] | None:
    """Decode a CDR message made of a std_msgs/Header and then only float64 fields.

    Returns (stamp_ns, values), or None when the bytes do not have the expected layout (the
    caller then uses the full deserializer). About 20x faster than generic deserialization.
    """
    n = _NDOUBLES[msgtype]
    if len(raw) < 16 or raw[0] != 0 or raw[1] not in (0, 1):
        return None
    little = raw[1] == 1
    e = "<" if little else ">"
    (slen,) = struct.unpack_from(e + "I", raw, 12)  # frame_id's length, after the stamp
    rel = 12 + slen                          # CDR alignment is relative to the payload (offset 4)
    rel += (-rel) % 8
    end = 4 + rel + 8 * n
    if not end <= len(raw) <= end + 7:          # allow trailing alignment padding only
        return None
    return stamp_ns(raw, little), list(_STRUCTS[(n, little)].unpack_from(raw, 4 + rel))


def safe_stop_status(msg: Any, topic: str = topics.DIAGNOSTICS) -> tuple[SafeStop | None, str | None]:
    """The controller's safe stop reported in one DiagnosticArray (None if it reports none), and a
    note when the time had to be taken from the header stamp.

    A status counts when it is named ``adaptive_force_controller`` (any namespace) and its message
    starts with "SAFE STOP"; other statuses are ignored.
    """
    st = msg.header.stamp
    stamp_ns = int(st.sec) * 1_000_000_000 + int(st.nanosec)
    for status in msg.status:
        name = str(status.name).rstrip("/").split("/")[-1]
        message = str(status.message)
        if name != CONTROLLER_STATUS or not message.startswith(SAFE_STOP_PREFIX):
            continue
        line = parse_safe_stop(message)
        t = _finite_float(line[0]) if line else None
        reason = line[1] if line else message[len(SAFE_STOP_PREFIX):].strip(" :,;")
        reason = " ".join(reason.split()) or "not given"
        if t is not None:
            t_ns = int(round(t * 1e9))
            exact = abs(stamp_ns - t_ns) <= 500_000      # the message gives t to the ms
            return SafeStop(t, stamp_ns if exact else t_ns, reason), None
        return (SafeStop(stamp_ns / 1e9, stamp_ns, reason, "header stamp"),
                f"{topic}: the safe-stop status {_short(message)!r} gives no readable time; "
                f"its header stamp ({stamp_ns * 1e-9:.3f} s) is used")
    return None, None


def _finite_float(text: str) -> float | None:
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def _short(text: str, limit: int = 120) -> str:
    text = " ".join(text.split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def parameter_value(v: Any) -> Any:
    """Python value of an rcl_interfaces/msg/ParameterValue."""
    kind = int(v.type)
    fields = {1: "bool_value", 2: "integer_value", 3: "double_value", 4: "string_value",
              5: "byte_array_value", 6: "bool_array_value", 7: "integer_array_value",
              8: "double_array_value", 9: "string_array_value"}
    if kind not in fields:
        return None
    val = getattr(v, fields[kind])
    if isinstance(val, np.ndarray):
        return val.tolist()
    if isinstance(val, (list, tuple)):
        return list(val)
    return val.item() if isinstance(val, np.generic) else val


def find_node(parameters: dict[str, dict[str, Any]] | None, name: str) -> dict[str, Any] | None:
    """Parameters of node `name` ('tissue_sim' matches '/tissue_sim', '/ns/tissue_sim', ...)."""
    if not parameters:
        return None
    candidates = [name, "/" + name]
    for c in candidates:
        if isinstance(parameters.get(c), dict):
            return parameters[c]
    for key, val in parameters.items():
        if isinstance(val, dict) and str(key).rstrip("/").split("/")[-1] == name:
            return val
    return None
