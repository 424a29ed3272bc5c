"""ROS 2 parameter files (`node_name: ros__parameters: {...}`), read strictly (no rclpy).

`/**` holds parameters for every node: a node takes those it has and ignores the rest, as in
ROS 2. A node's own section must name only parameters the node has: a typo stops the node.
A key given twice in one mapping (yaml's SafeLoader keeps the last silently), nesting deeper
than MAX_DEPTH (the composer recurses: a RecursionError) and a file over MAX_BYTES (minutes of
parsing) are refused, each with one line naming the file.
"""
from __future__ import annotations

from collections.abc import Hashable

import yaml

from kb_common.spec import ConfigError

WILDCARD = "/**"
MAX_DEPTH = 32  # nested mappings/sequences; paper.yaml uses 4
MAX_BYTES = 1 << 20  # 1 MiB; paper.yaml is about 4 KiB


class _Refused(yaml.YAMLError):
    """What the strict loader refuses; its message already names the line."""


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys and nesting deeper than MAX_DEPTH."""

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise _Refused(f"line {mark.line + 1}: nested deeper than {MAX_DEPTH} levels")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        first_line = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue  # `<<: *base` is YAML's own way of overriding keys
            key = self.construct_object(key_node, deep=True)
            if not isinstance(key, Hashable):
                continue  # SafeLoader refuses it below
            line = key_node.start_mark.line + 1
            if key in first_line:
                raise _Refused(f"line {line}: duplicate key '{key}' (first at line {first_line[key]})")
            first_line[key] = line
        return super().construct_mapping(node, deep)


_StrictLoader.add_constructor("tag:yaml.org,2002:map", _StrictLoader.construct_yaml_map)


def _read(path: str) -> str:
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read(MAX_BYTES + 1)  # never more: a huge file is refused, not parsed
    except OSError as err:
        raise ConfigError(f"cannot read parameter file {path}: {err.strerror}") from None
    except UnicodeDecodeError as err:
        raise ConfigError(f"parameter file {path} is not UTF-8 text: {err.reason} at byte {err.start}") from None
    if len(text.encode("utf-8")) > MAX_BYTES:
        raise ConfigError(f"parameter file {path} is larger than {MAX_BYTES // 1024} KiB: not a parameter file")
    return text


def load(path: str) -> dict[str, dict]:
    """{section name: {parameter: value}} of a parameter file; ConfigError if malformed."""
    text = _read(path)
    try:
        doc = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except _Refused as err:
        raise ConfigError(f"parameter file {path} {err}") from None
    except yaml.YAMLError as err:
        raise ConfigError(f"parameter file {path} is not valid YAML: {' '.join(str(err).split())}") from None
    if not isinstance(doc, dict):
        raise ConfigError(f"parameter file {path} must map node names to 'ros__parameters'")
    sections = {}
    for node, body in doc.items():
        if not isinstance(body, dict) or set(body) != {"ros__parameters"} or not isinstance(
                body["ros__parameters"], dict):
            raise ConfigError(f"parameter file {path}: section '{node}' must hold exactly 'ros__parameters:'"
                              " with a mapping of parameters")
        sections[str(node)] = _flatten(body["ros__parameters"])
    return sections


def _flatten(params: dict, prefix: str = "") -> dict:
    flat = {}
    for key, value in params.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def own_section(sections: dict, node_name: str) -> dict:
    """The parameters a file gives this node by name (not through the wildcard)."""
    own = {}
    for key in (node_name, "/" + node_name):
        own.update(sections.get(key, {}))
    return own


def for_node(sections: dict, node_name: str) -> dict:
    """Wildcard then own section, as the node would see them (unknown wildcard keys kept)."""
    return {**sections.get(WILDCARD, {}), **own_section(sections, node_name)}


def cli_overrides(argv) -> dict:
    """Names given with `-p NAME:=VALUE` / `--param NAME:=VALUE` (values as strings)."""
    found = {}
    for flag, arg in zip(argv, argv[1:]):
        if flag in ("-p", "--param") and ":=" in arg:
            name, value = arg.split(":=", 1)
            found[name] = value
    return found
