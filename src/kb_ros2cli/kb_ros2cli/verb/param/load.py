"""kb_param load NODE FILE: set a running node's parameters from a parameter file, live.

The file's section for the node (and the `/**` section's names that the node has) are set one at
a time, each as `kb_param set` does: converted to the declared type where lossless, then
validated by the node. A value equal to the node's current one is left alone, so that a dump
(read-only parameters included) loads back. What the node refused, or does not have, is named
on one error line (exit 1); the rest is set.
"""
from __future__ import annotations

from kb_common import param_file
from kb_common.spec import ConfigError
from kb_ros2cli.api.param_client import ParamError
from kb_ros2cli.api.params import add_node_argument, plain, session
from kb_ros2cli.api.tool import CliError

HELP = "set the node's parameters from a parameter file, live"


def add_arguments(parser):
    add_node_argument(parser)
    parser.add_argument("file", metavar="FILE", help="a ROS 2 parameter file (as kb_param dump writes)")


def wanted_values(path: str, name: str, current: dict) -> dict:
    """{parameter: value} the file gives node `name`: its own section over the wildcard's names it has."""
    try:
        sections = param_file.load(path)
    except ConfigError as err:
        raise CliError(str(err)) from None
    own = param_file.own_section(sections, name)
    shared = {k: v for k, v in sections.get(param_file.WILDCARD, {}).items() if k in current}
    if not own and not shared:
        raise CliError(f"parameter file {path} has no section for /{name} (nor {param_file.WILDCARD} values it has)")
    return {**shared, **own}


def run(args) -> int:
    with session(args) as (client, target):
        current = client.dump(target)
        refused = []
        for name, value in wanted_values(args.file, target.lstrip("/"), current).items():
            if name not in current:
                refused.append(f"{name}: no such parameter")
            elif plain(current[name]) == value:
                print(f"Parameter {name} unchanged")
            else:
                try:
                    client.set_as(target, name, value)
                    print(f"Set parameter {name} successful", flush=True)
                except ParamError as err:
                    refused.append(str(err).removeprefix(f"{target} refused "))
        if refused:
            raise CliError(f"{target} refused {len(refused)} parameter(s) of {args.file}: {'; '.join(refused)}")
    return 0
