"""Messages as text and back: plain data and YAML from a message, a message from YAML (what
`ros2 topic pub` and `ros2 service call` take), the class of a type name."""
from __future__ import annotations

import array
import re
from importlib import import_module

import yaml

from kb_ros2cli.api.tool import CliError

_SEQUENCE = re.compile(r"^sequence<([\w/]+)(?:, \d+)?>$|^([\w/]+)\[\d*\]$")
_FLOATS = {"double", "float"}
_INTS = {"int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "octet", "char"}


def to_plain(value):
    """A ROS message (or field value) as plain dicts, lists and scalars, fields in message order."""
    if hasattr(value, "get_fields_and_field_types"):
        return {name: _field(getattr(value, name), kind) for name, kind in value.get_fields_and_field_types().items()}
    if isinstance(value, (list, tuple, array.array)) or type(value).__module__ == "numpy":
        if hasattr(value, "tolist"):
            value = value.tolist()
        if isinstance(value, (list, tuple)):
            return [to_plain(v) for v in value]
        return value  # a numpy scalar turned into a Python one
    if isinstance(value, bytes):
        return list(value)
    return value


def _field(value, kind: str):
    """A field as plain data; a single `byte` (rclpy: bytes of length 1, e.g. DiagnosticStatus.level) as its number."""
    if kind == "octet" and isinstance(value, bytes) and len(value) == 1:
        return value[0]
    return to_plain(value)


def yaml_text(plain) -> str:
    if not isinstance(plain, dict) or not plain:
        return yaml.safe_dump(plain, default_flow_style=False, allow_unicode=True)
    return yaml.safe_dump(plain, default_flow_style=False, sort_keys=False, allow_unicode=True, width=1_000_000)


def message_text(msg) -> str:
    return yaml_text(to_plain(msg))


def interface_class(type_name: str, kind: str = "msg"):
    """'geometry_msgs/msg/WrenchStamped' (or 'geometry_msgs/WrenchStamped') -> the Python class of
    that message (kind 'msg') or service ('srv'); CliError if not installed or not that kind."""
    parts = type_name.strip("/").split("/")
    if len(parts) == 2:
        parts.insert(1, kind)
    if len(parts) != 3 or parts[1] != kind:
        raise CliError(f"cannot use {type_name!r} as a {'message' if kind == 'msg' else 'service'} type")
    package, _, name = parts
    try:
        return getattr(import_module(f"{package}.{kind}"), name)
    except (ImportError, AttributeError):
        raise CliError(f"{'message' if kind == 'msg' else 'service'} type {type_name} is not installed here") from None


def message_class(type_name: str):
    return interface_class(type_name, "msg")


def stamp_ns(msg):
    """The message's own time (header.stamp, or Clock.clock) in ns, or None."""
    header = getattr(msg, "header", None)
    stamp = getattr(header, "stamp", None) if header is not None else getattr(msg, "clock", None)
    if stamp is None or not hasattr(stamp, "nanosec"):
        return None
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def from_yaml(cls, text: str):
    """An instance of message class cls with the fields a YAML mapping gives ('{}' or '' for the
    defaults); CliError naming the field that does not fit."""
    try:
        data = yaml.safe_load(text) if text.strip() else {}
    except yaml.YAMLError as err:
        raise CliError(f"the values are not valid YAML: {' '.join(str(err).split())}") from None
    msg = cls()
    fill(msg, {} if data is None else data, cls.__name__)
    return msg


def fill(msg, data, path: str):
    if not isinstance(data, dict):
        raise CliError(f"{path} takes a mapping of its fields, not {data!r}")
    fields = msg.get_fields_and_field_types()
    for name, value in data.items():
        if name not in fields:
            raise CliError(f"{path} has no field {name!r} (fields: {', '.join(fields)})")
        where = f"{path}.{name}"
        current = getattr(msg, name)
        if hasattr(current, "get_fields_and_field_types"):
            fill(current, value, where)
            continue
        try:
            setattr(msg, name, _value(fields[name], value, where))
        except (AssertionError, TypeError, ValueError) as err:  # the setter's own check (e.g. a range)
            raise CliError(f"{where} cannot be {value!r} (a {fields[name]}): {err}") from None


def _value(kind: str, value, where: str):
    """value converted to a field of kind (e.g. 'double', 'sequence<double>', 'geometry_msgs/Point[]')."""
    seq = _SEQUENCE.match(kind)
    if seq:
        if not isinstance(value, list):
            raise CliError(f"{where} takes a list, not {value!r}")
        inner = seq.group(1) or seq.group(2)
        return [_value(inner, v, f"{where}[{i}]") for i, v in enumerate(value)]
    if "/" in kind:  # a nested message in a sequence
        element = message_class(kind)()
        fill(element, value, where)
        return element
    base = kind.split("<")[0]
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if base in _FLOATS and number:
        return float(value)
    if base in _INTS and number and float(value).is_integer():
        return bytes([int(value)]) if base == "octet" else int(value)
    if (base == "boolean" and isinstance(value, bool)) or (base in ("string", "wstring") and isinstance(value, str)):
        return value
    raise CliError(f"{where} cannot be {value!r} (a {kind})")
