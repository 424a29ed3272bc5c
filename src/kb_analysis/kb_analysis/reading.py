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

import struct
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from kb_common import topics
from kb_common.bag_limits import BagLimitError, check_bag, count_mismatches
from .bag_data import (DIAG_TYPE, EVENT_TYPE, FIELDS, NOT_SERIES, SPECS_BY_ROLE, TOPIC_SPECS, BagData, BagError,
                       SafeStop, Series, TopicSpec, extract_values, fast_decode_stamped, normalize_type,
                       parameter_value, safe_stop_status)
from .safety_findings import DiagnosticFindings

PARAMETERS_KEY, RUN_KEY = topics.PARAMETERS_KEY, topics.RUN_KEY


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
        check_bag(bag)  # before rosbags inflates anything (kb_common.bag_limits)
    except (BagLimitError, OSError) as exc:
        raise BagError(_oneline(exc)) from None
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
            notes += [f"metadata.yaml disagrees with the storage: {m}" for m in count_mismatches(reader.readers[0])]
        topics = {name: (normalize_type(info.msgtype or "?"), int(info.msgcount))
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
                                 if s.msgtype not in NOT_SERIES}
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
                    fast = (st.sec * 1_000_000_000 + st.nanosec, extract_values(msg, spec.msgtype))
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
            fields = FIELDS[spec.msgtype]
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


def _oneline(exc: BaseException) -> str:
    text = " ".join(str(a) for a in exc.args) if exc.args else type(exc).__name__
    text = " ".join(text.split())
    return text if len(text) <= 300 else text[:297] + "..."
