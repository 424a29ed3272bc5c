"""What the param and lifecycle verbs share: a client session on one node, and parameter values
and descriptors as ros2 param prints them."""
from __future__ import annotations

import contextlib

import yaml

from kb_ros2cli.api.param_client import ParamClient, ParamError, node_path
from kb_ros2cli.api.tool import CliError, add_timeout, tool_node

# rclpy's own, read-only, and not something a user sets from a file of this suite's parameters.
DUMP_SKIP = frozenset({"start_type_description_service"})

_TYPE_NAMES = {
    1: "Boolean", 2: "Integer", 3: "Double", 4: "String", 5: "Byte array", 6: "Boolean array",
    7: "Integer array", 8: "Double array", 9: "String array",
}


def add_node_argument(parser, services: str = "parameter"):
    parser.add_argument("node", metavar="NODE", help="node name, e.g. /adaptive_force_controller")
    add_timeout(parser, f"the node's {services} services")


@contextlib.contextmanager
def session(args, client_class=ParamClient, hint=lambda target: ""):
    """(client, '/node') on a tool node of args.prog; a ParamError leaves as a CliError (its
    message, then hint(target))."""
    with tool_node(args.prog) as (node, executor):
        target = node_path(args.node)
        try:
            yield client_class(node, executor, timeout=args.timeout), target
        except ParamError as err:
            raise CliError(f"{err}{hint(target)}") from None


def type_name(ptype: int) -> str:
    return _TYPE_NAMES.get(ptype, "Not set")


def format_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    return str(value)


def parse_value(text: str):
    """VALUE as ros2 param set reads it: YAML, falling back to the plain string."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    if value is None and text.strip() not in ("null", "~", "Null", "NULL"):
        return text  # e.g. an empty string
    if isinstance(value, tuple):
        value = list(value)
    if value is None or isinstance(value, dict):
        raise CliError(f"cannot set a parameter to {text!r} (not a bool, number, string or list)")
    return value


def plain(value):
    """Parameter values as plain YAML-dumpable Python (arrays come back as array.array/lists)."""
    if isinstance(value, (list, tuple)) or type(value).__name__ == "array":
        return [plain(v) for v in value]
    if isinstance(value, bytes):
        return list(value)
    return value


def dump_text(node_name: str, params: dict) -> str:
    """`/node: ros__parameters: {...}` with dotted names nested, as ros2 param dump writes it."""
    tree: dict = {}
    for name in sorted(params):
        if name in DUMP_SKIP:
            continue
        *groups, leaf = name.split(".")
        level = tree
        for g in groups:
            level = level.setdefault(g, {})
        level[leaf] = plain(params[name])
    return yaml.safe_dump({node_name: {"ros__parameters": tree}}, default_flow_style=False, sort_keys=False,
                          allow_unicode=True)


def _range_lines(r) -> list[str]:
    return [f"    Min value: {r.from_value}", f"    Max value: {r.to_value}"] + ([f"    Step: {r.step}"] if r.step else [])


def describe_text(descriptor) -> str:
    lines = [f"Parameter name: {descriptor.name}", f"  Type: {type_name(descriptor.type)}"]
    if descriptor.description:
        lines.append(f"  Description: {descriptor.description}")
    constraints = ["    Read only: true"] if descriptor.read_only else []
    for r in (*descriptor.floating_point_range, *descriptor.integer_range):
        constraints += _range_lines(r)
    if descriptor.additional_constraints:
        constraints.append(f"    Additional constraints: {descriptor.additional_constraints}")
    if constraints:
        lines += ["  Constraints:", *constraints]
    return "\n".join(lines)
