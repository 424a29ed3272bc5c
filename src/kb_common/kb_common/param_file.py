"""ROS 2 parameter files (`node_name: ros__parameters: {...}`), read strictly (no rclpy).

`/**` holds parameters for every node: a node takes those it has and ignores the rest, as in
ROS 2. A node's own section must name only parameters the node has: a typo stops the node.
"""
from __future__ import annotations

import yaml

from kb_common.spec import ConfigError

WILDCARD = "/**"


def load(path: str) -> dict[str, dict]:
    """{section name: {parameter: value}} of a parameter file; ConfigError if malformed."""
    try:
        with open(path, encoding="utf-8") as f:
            doc = yaml.safe_load(f)
    except OSError as err:
        raise ConfigError(f"cannot read parameter file {path}: {err.strerror}") from None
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
