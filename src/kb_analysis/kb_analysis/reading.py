"""Read a rosbag2 bag of the suite into numpy series, one per topic role.

Only `rosbags` is used (no rclpy), so bags recorded on any machine, in MCAP or sqlite3 storage,
can be read. Every problem with the input is raised as :class:`BagError` with a one-line message
meant for the user.

Times are kept as integer nanoseconds (``stamp_ns``, from ``header.stamp``; ``log_ns``, the bag's
log time) so that series can be aligned exactly by stamp.

The controller's safe stop is read from ``/diagnostics`` when the bag has it: the first status named
``adaptive_force_controller`` whose message is ``SAFE STOP since t = T s: REASON``
(kb_force_control's controller node). Bags without the topic have no safe-stop information.
"""

from __future__ import annotations

import dataclasses
import math
import re
import struct
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .safety_findings import DiagnosticFindings

PARAMETERS_KEY = "kb.parameters"
RUN_KEY = "kb.run"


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
    TopicSpec("contact_wrench", "/tissue/contact_wrench", "geometry_msgs/msg/WrenchStamped",
              True, "true contact force Fe (force error, Fig. 6/7)"),
    TopicSpec("force_reference", "/force_reference", "geometry_msgs/msg/WrenchStamped",
              True, "desired force Fd (force error, Fig. 5-7)"),
    TopicSpec("tissue_pose", "/tissue/pose", "geometry_msgs/msg/PoseStamped",
              False, "tissue motion (Fig. 4)"),
    TopicSpec("parameter_estimates", "/adaptive_force_controller/parameter_estimates",
              "std_msgs/msg/Float64MultiArray", False, "parameter estimates (Fig. 8)"),
    TopicSpec("control_input", "/adaptive_force_controller/control_input",
              "geometry_msgs/msg/AccelStamped", False, "control input u (Fig. 9)"),
    TopicSpec("wrench_command", "/d2m2/wrench_command", "geometry_msgs/msg/WrenchStamped",
              False, "commanded wrench Fa (loop timing)"),
    TopicSpec("wrench_filtered", "/force_sensor/wrench_filtered", "geometry_msgs/msg/WrenchStamped",
              False, "filtered measured force (loop timing)"),
    TopicSpec("ee_pose", "/d2m2/ee_pose", "geometry_msgs/msg/PoseStamped",
              False, "tool-tip pose (loop timing)"),
    TopicSpec("parameter_events", "/parameter_events", "rcl_interfaces/msg/ParameterEvent",
              False, "parameter changes during the run (report)"),
    TopicSpec("diagnostics", "/diagnostics", "diagnostic_msgs/msg/DiagnosticArray",
              False, "the controller's safe stop (report, tracking metrics)", lenient=True),
)
EVENT_TYPE = "rcl_interfaces/msg/ParameterEvent"
DIAG_TYPE = "diagnostic_msgs/msg/DiagnosticArray"
_NOT_SERIES = (EVENT_TYPE, DIAG_TYPE)        # roles read into BagData fields, not into a Series
CONTROLLER_STATUS = "adaptive_force_controller"
SAFE_STOP_PREFIX = "SAFE STOP"
# controller_node._status: f"SAFE STOP since t = {t:.3f} s: {reason}"
_SAFE_STOP_RE = re.compile(r"SAFE STOP since t = (?P<t>\S+) s: (?P<reason>.*)\Z", re.S)
SPECS_BY_ROLE = {s.role: s for s in TOPIC_SPECS}

# Layout of the numeric columns extracted per message type.
_FIELDS: dict[str, tuple[str, ...]] = {
    "geometry_msgs/msg/WrenchStamped": ("fx", "fy", "fz", "tx", "ty", "tz"),
    "geometry_msgs/msg/PoseStamped": ("px", "py", "pz", "qx", "qy", "qz", "qw"),
    "geometry_msgs/msg/AccelStamped": ("ax", "ay", "az", "alx", "aly", "alz"),
}


def _normalize_type(msgtype: str) -> str:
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


def _recover_hint(bag: Path) -> str:
    """For a bag with an MCAP: kb_bag_recover rebuilds a closed bag from its whole messages."""
    if not any(bag.glob("*.mcap")):
        return ""
    return f"; `kb_bag_recover {bag}` writes its whole messages as a readable bag, {bag}_recovered"


def resolve_bag_path(path: str | Path) -> Path:
    """Return the bag directory for `path` (a bag directory, its metadata.yaml or a storage file).

    Raises BagError if the path does not exist or is not a rosbag2 bag.
    """
    p = Path(path)
    if not p.exists():
        raise BagError(f"{p}: no such file or directory")
    if p.is_file():
        if p.name == "metadata.yaml" or p.suffix in (".mcap", ".db3"):
            parent = p.parent
            if (parent / "metadata.yaml").is_file():
                return parent
            raise BagError(f"{p}: bag has no metadata.yaml next to it (truncated or incomplete bag)")
        raise BagError(f"{p}: not a rosbag2 bag (expected a bag directory containing metadata.yaml)")
    if not (p / "metadata.yaml").is_file():
        storage = sorted(x.name for x in p.iterdir() if x.suffix in (".mcap", ".db3"))
        if storage:
            raise BagError(f"{p}: metadata.yaml is missing (truncated or incomplete bag; "
                           f"storage files present: {', '.join(storage)}){_recover_hint(p)}")
        raise BagError(f"{p}: not a rosbag2 bag (no metadata.yaml)")
    return p


def _load_yaml_custom(custom: dict[str, str], key: str, notes: list[str]) -> Any:
    text = custom.get(key)
    if text is None:
        notes.append(f"bag metadata has no custom_data '{key}'")
        return None
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        notes.append(f"custom_data '{key}' is not valid YAML ({first}); ignored")
        return None
    if not isinstance(value, dict):
        notes.append(f"custom_data '{key}' is not a YAML mapping; ignored")
        return None
    return value


def _extract(msg: Any, msgtype: str) -> list[float]:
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
    sec, nsec, slen = struct.unpack_from(e + "iII", raw, 4)
    rel = 12 + slen                          # CDR alignment is relative to the payload (offset 4)
    rel += (-rel) % 8
    end = 4 + rel + 8 * n
    if not end <= len(raw) <= end + 7:          # allow trailing alignment padding only
        return None
    return sec * 1_000_000_000 + nsec, list(_STRUCTS[(n, little)].unpack_from(raw, 4 + rel))


def parse_topic_overrides(items: list[str] | None) -> dict[str, str]:
    """Parse ``ROLE=/topic`` (or ``/default/topic=/topic``) items into role -> topic."""
    out: dict[str, str] = {}
    by_topic = {s.topic: s.role for s in TOPIC_SPECS}
    for item in items or []:
        key, sep, topic = item.partition("=")
        key, topic = key.strip(), topic.strip()
        if not sep or not key or not topic:
            raise BagError(f"--topic expects NAME=/topic, got {item!r}")
        role = key if key in SPECS_BY_ROLE else by_topic.get(key)
        if role is None:
            raise BagError(f"--topic: unknown name {key!r}; known: {', '.join(SPECS_BY_ROLE)}")
        if not topic.startswith("/"):
            topic = "/" + topic
        out[role] = topic
    return out


def read_bag(path: str | Path, topic_overrides: dict[str, str] | None = None) -> BagData:
    """Read the suite's topics from a bag.

    Header-less parameter estimates are paired by order with the control-input messages (the k-th
    estimate belongs to the k-th control input); if their counts differ, their log time is used,
    shifted by the median (stamp - log time) offset of the control input when available.
    """
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import Stores, get_typestore

    bag = resolve_bag_path(path)
    overrides = topic_overrides or {}
    roles = {s.role: overrides.get(s.role, s.topic) for s in TOPIC_SPECS}
    notes: list[str] = []
    try:
        reader = AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY))
        reader.open()
    except (AnyReaderError, FileNotFoundError) as exc:
        raise BagError(f"{bag}: cannot open bag (truncated or corrupt?): {_oneline(exc)}{_recover_hint(bag)}") from None
    except Exception as exc:  # noqa: BLE001 - corrupt input can fail anywhere in the parser
        raise BagError(f"{bag}: cannot open bag (corrupt or truncated?): {_oneline(exc)}") from None

    try:
        storage = "unknown"
        custom: dict[str, str] = {}
        if reader.readers:
            dirreader = getattr(reader.readers[0], "storage", None)
            meta = getattr(dirreader, "metadata", None)
            custom = dict(getattr(meta, "custom", None) or {})
            plugins = getattr(dirreader, "storages", None) or [None]
            storage = type(plugins[0]).__name__
            storage = {"McapReader": "mcap", "Sqlite3Reader": "sqlite3"}.get(storage, storage)
        topics = {name: (_normalize_type(info.msgtype or "?"), int(info.msgcount))
                  for name, info in reader.topics.items()}

        wanted: dict[str, list[TopicSpec]] = {}      # topic -> roles read from it
        missing: dict[str, str] = {}
        for spec in TOPIC_SPECS:
            topic = roles[spec.role]
            if topic not in topics:
                if spec.required:
                    hint = "" if spec.role in overrides else \
                        f"; if it is recorded under another name use --topic {spec.role}=/name"
                    raise BagError(f"{bag}: bag lacks topic {topic} ({spec.msgtype}), needed for "
                                   f"the {spec.purpose}{hint}")
                missing[spec.role] = topic
                continue
            have = topics[topic][0]
            if have != spec.msgtype and spec.lenient:
                notes.append(f"topic {topic} has type {have}, expected {spec.msgtype}: "
                             f"{spec.purpose} skipped")
                missing[spec.role] = topic
                continue
            if have != spec.msgtype:
                raise BagError(f"{bag}: topic {topic} has type {have}, expected {spec.msgtype}")
            wanted.setdefault(topic, []).append(spec)

        rows: dict[str, list] = {s.role: [] for specs in wanted.values() for s in specs
                                 if s.msgtype not in _NOT_SERIES}
        changes: list[tuple[int, str, str, Any]] = []
        safe_stop: SafeStop | None = None
        findings = DiagnosticFindings()
        diag_count, diag_bad, stop_note = 0, 0, None
        conns = [c for c in reader.connections if c.topic in wanted]
        for conn, log_ns, raw in reader.messages(connections=conns):
            specs = wanted[conn.topic]
            spec = specs[0]                     # roles sharing a topic share its type
            if spec.msgtype == DIAG_TYPE:
                diag_count += 1
                try:
                    msg = reader.deserialize(raw, conn.msgtype)
                    found, note = safe_stop_status(msg, conn.topic)
                    findings.scan(msg)
                except Exception:  # noqa: BLE001 - malformed bytes fail anywhere in the decoder
                    diag_bad += 1
                    continue
                if found is not None and (safe_stop is None or found.stamp_ns < safe_stop.stamp_ns):
                    safe_stop, stop_note = found, note
                continue
            if spec.msgtype == EVENT_TYPE:
                msg = reader.deserialize(raw, conn.msgtype)
                # the event's own stamp is its node's wall clock (the nodes do not use sim time);
                # the recorder logs it at the latest sim stamp it has seen: the run's time
                for prm in msg.changed_parameters:
                    changes.append((log_ns, str(msg.node), str(prm.name), parameter_value(prm.value)))
                continue
            if spec.msgtype == "std_msgs/msg/Float64MultiArray":
                msg = reader.deserialize(raw, conn.msgtype)
                row = (0, log_ns, list(msg.data))
            else:
                fast = fast_decode_stamped(raw, spec.msgtype)
                if fast is None:
                    msg = reader.deserialize(raw, conn.msgtype)
                    st = msg.header.stamp
                    fast = (st.sec * 1_000_000_000 + st.nanosec, _extract(msg, spec.msgtype))
                row = (fast[0], log_ns, fast[1])
            for sp in specs:
                rows[sp.role].append(row)
    except BagError:
        raise
    except (AnyReaderError, struct.error, EOFError, OSError, ValueError, KeyError, IndexError,
            AssertionError) as exc:
        raise BagError(f"{bag}: cannot read messages (corrupt or truncated bag?): "
                       f"{_oneline(exc)}") from None
    except Exception as exc:  # noqa: BLE001 - e.g. rosbags ReaderError subclasses, zstd errors
        raise BagError(f"{bag}: cannot read messages (corrupt or truncated bag?): "
                       f"{type(exc).__name__}: {_oneline(exc)}") from None
    finally:
        try:
            reader.close()
        except Exception:  # noqa: BLE001
            pass

    series: dict[str, Series] = {}
    for role, data in rows.items():
        spec = SPECS_BY_ROLE[role]
        topic = roles[role]
        if not data:
            if spec.required:
                raise BagError(f"{bag}: topic {topic} has no messages, needed for the {spec.purpose}")
            missing[role] = topic
            notes.append(f"topic {topic} is present but empty")
            continue
        stamp = np.array([d[0] for d in data], dtype=np.int64)
        log = np.array([d[1] for d in data], dtype=np.int64)
        if spec.msgtype == "std_msgs/msg/Float64MultiArray":
            width = max(len(d[2]) for d in data)
            if width == 0:
                missing[role] = topic
                notes.append(f"topic {topic}: every message has an empty data array; ignored")
                continue
            vals = np.full((len(data), width), np.nan)
            for i, d in enumerate(data):
                vals[i, :len(d[2])] = d[2]
            fields = tuple(f"theta{i + 1}" for i in range(width))
        else:
            vals = np.array([d[2] for d in data], dtype=float)
            fields = _FIELDS[spec.msgtype]
        if spec.msgtype != "std_msgs/msg/Float64MultiArray" and len(stamp) > 1 and \
                np.unique(stamp).size < 0.5 * len(stamp):
            notes.append(f"{topic}: header stamps are mostly repeated (unset?); log time used")
            stamp = log.copy()
        order = np.argsort(stamp, kind="stable") if spec.msgtype != \
            "std_msgs/msg/Float64MultiArray" else np.argsort(log, kind="stable")
        series[role] = Series(topic, spec.msgtype, stamp[order], log[order], vals[order], fields)

    est = series.get("parameter_estimates")
    if est is not None:
        ctrl = series.get("control_input")
        if ctrl is not None and len(ctrl) == len(est):
            # k-th estimate <-> k-th control input, both in publication (log) order
            ctrl_by_log = ctrl.stamp_ns[np.argsort(ctrl.log_ns, kind="stable")]
            est.stamp_ns = ctrl_by_log.copy()
            est.time_source = f"paired by order with {ctrl.topic}"
        else:
            offset = 0
            if ctrl is not None:
                offset = int(np.median(ctrl.stamp_ns - ctrl.log_ns))
                notes.append(f"{est.topic} has {len(est)} messages but {ctrl.topic} has "
                             f"{len(ctrl)}: estimates timed by log time")
            else:
                notes.append(f"{est.topic} timed by log time (no control-input topic)")
            est.stamp_ns = est.log_ns + offset
            est.time_source = "log time" + (f" + {offset * 1e-9:.6g} s" if offset else "")

    if diag_bad:
        notes.append(f"{diag_bad} of {diag_count} message(s) on {roles['diagnostics']} could not "
                     "be decoded (malformed); ignored")
    if stop_note:
        notes.append(stop_note)
    parameters = _load_yaml_custom(custom, PARAMETERS_KEY, notes)
    run = _load_yaml_custom(custom, RUN_KEY, notes)
    for role, topic in missing.items():
        if topic not in topics:
            notes.append(f"topic {topic} absent: {SPECS_BY_ROLE[role].purpose} skipped")

    stamped = [s.stamp_ns[0] for r, s in series.items()]
    t0 = int(min(stamped))
    return BagData(path=bag, storage=storage, topics=topics, roles=roles, series=series,
                   missing=missing, parameters=parameters, run=run, custom_data=custom,
                   notes=notes, t0_ns=t0, parameter_changes=sorted(changes), safe_stop=safe_stop,
                   findings=findings)


def safe_stop_status(msg: Any, topic: str = "/diagnostics") -> tuple[SafeStop | None, str | None]:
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
        match = _SAFE_STOP_RE.match(message)
        t = _finite_float(match.group("t")) if match else None
        reason = match.group("reason") if match else message[len(SAFE_STOP_PREFIX):].strip(" :,;")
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


def _oneline(exc: BaseException) -> str:
    text = " ".join(str(a) for a in exc.args) if exc.args else type(exc).__name__
    text = " ".join(text.split())
    return text if len(text) <= 300 else text[:297] + "..."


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
