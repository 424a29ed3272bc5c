"""kb_param: `ros2 param` for this suite (the ros2 CLI is not on PyPI), over the standard
parameter services of a running node.

    kb_param list NODE                 names of the node's parameters
    kb_param get NODE NAME [--hide-type]
    kb_param set NODE NAME VALUE       VALUE is YAML: 1.5, [1.0, 2.0], true, reference
    kb_param describe NODE NAME        description, type, constraints, read-only
    kb_param dump NODE [--output FILE] YAML usable as --ros-args --params-file FILE

NODE works with or without the leading slash. Every command takes --timeout SECONDS (default 5):
a node that does not answer within it is an error. Errors print one line
`kb_param: error: ...` on stderr and exit 1; a refused set prints the node's reason; bad
arguments exit 2.
"""
from __future__ import annotations

import argparse
import sys

import yaml

from kb_bringup.cli import CliError, service_tool, tool_node

PROG = "kb_param"

# rclpy's own, read-only, and not something a user sets from a file of this suite's parameters.
DUMP_SKIP = frozenset({"start_type_description_service"})

_TYPE_NAMES = {
    1: "Boolean", 2: "Integer", 3: "Double", 4: "String", 5: "Byte array", 6: "Boolean array",
    7: "Integer array", 8: "Double array", 9: "String array",
}


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description="Parameters of a running node (like ros2 param).")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name, help_text):
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.add_argument("node", metavar="NODE", help="node name, e.g. /adaptive_force_controller")
        p.add_argument("--timeout", type=float, default=5.0, metavar="SECONDS",
                       help="how long to wait for the node's parameter services (default 5)")
        return p

    command("list", "list the node's parameter names")
    p = command("get", "print a parameter's value")
    p.add_argument("name", metavar="NAME")
    p.add_argument("--hide-type", action="store_true", help="print the value only")
    p = command("set", "set a parameter (VALUE is parsed as YAML)")
    p.add_argument("name", metavar="NAME")
    p.add_argument("value", metavar="VALUE")
    p = command("describe", "print a parameter's descriptor")
    p.add_argument("name", metavar="NAME")
    p = command("dump", "print the node's parameters as a parameter file")
    p.add_argument("--output", "-o", metavar="FILE", help="write the YAML to FILE instead of stdout")
    return parser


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


def _plain(value):
    """Parameter values as plain YAML-dumpable Python (arrays come back as array.array/lists)."""
    if isinstance(value, (list, tuple)) or type(value).__name__ == "array":
        return [_plain(v) for v in value]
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
        level[leaf] = _plain(params[name])
    return yaml.safe_dump({node_name: {"ros__parameters": tree}}, default_flow_style=False, sort_keys=False,
                          allow_unicode=True)


def describe_text(descriptor) -> str:
    lines = [f"Parameter name: {descriptor.name}", f"  Type: {type_name(descriptor.type)}"]
    if descriptor.description:
        lines.append(f"  Description: {descriptor.description}")
    constraints = []
    if descriptor.read_only:
        constraints.append("    Read only: true")
    for r in descriptor.floating_point_range:
        constraints += [f"    Min value: {r.from_value}", f"    Max value: {r.to_value}"]
        if r.step:
            constraints.append(f"    Step: {r.step}")
    for r in descriptor.integer_range:
        constraints += [f"    Min value: {r.from_value}", f"    Max value: {r.to_value}"]
        if r.step:
            constraints.append(f"    Step: {r.step}")
    if descriptor.additional_constraints:
        constraints.append(f"    Additional constraints: {descriptor.additional_constraints}")
    if constraints:
        lines += ["  Constraints:", *constraints]
    return "\n".join(lines)


def _run(args) -> int:
    from kb_bringup.param_client import ParamClient, ParamError, node_path

    with tool_node("kb_param") as (node, executor):
        client = ParamClient(node, executor, timeout=args.timeout)
        target = node_path(args.node)
        try:
            if args.command == "list":
                for name in client.list(target):
                    print(f"  {name}")
            elif args.command == "get":
                value, ptype = client.get_one(target, args.name)
                text = format_value(_plain(value))
                print(text if args.hide_type else f"{type_name(ptype)} value is: {text}")
            elif args.command == "set":
                client.set_as(target, args.name, parse_value(args.value))
                print("Set parameter successful")
            elif args.command == "describe":
                print(describe_text(client.descriptor(target, args.name)))
            elif args.command == "dump":
                text = dump_text(target, client.dump(target))
                if args.output:
                    try:
                        with open(args.output, "w", encoding="utf-8") as f:
                            f.write(text)
                    except OSError as err:
                        raise CliError(f"cannot write {args.output}: {err.strerror}") from None
                    print(f"Saved parameters of {target} to {args.output}")
                else:
                    sys.stdout.write(text)
        except ParamError as err:
            raise CliError(str(err)) from None
        return 0


def main(argv=None) -> int:
    return service_tool(PROG, _parser(), _run, argv)


if __name__ == "__main__":
    sys.exit(main())
