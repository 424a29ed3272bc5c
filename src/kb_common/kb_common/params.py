"""Parameters declared once per node, with descriptors, validation and no silent defaults.

A node lists its parameters as `Param` specs; `declare(node, specs, check)` declares them all
with a ParameterDescriptor (description with units, range, read_only), installs one validation
callback (finite, in range, one of the choices, then the node's own cross-check), refuses
a parameter file that names a parameter the node does not have, and names an undeclared
parameter that a set_parameters request asks for.
"""
from __future__ import annotations

import sys
from typing import Callable

import yaml
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterValueException, ParameterException, ParameterNotDeclaredException
from rclpy.parameter import Parameter

from kb_common import param_file
from kb_common.spec import ROS_OWN, SEQUENCES, ConfigError, Param, given_text, quote


def descriptor(p: Param) -> ParameterDescriptor:
    """The ParameterDescriptor a user sees with kb_param describe / ros2 param describe."""
    d = ParameterDescriptor(name=p.name, description=p.description, read_only=p.read_only)
    if p.choices:
        d.additional_constraints = "one of: " + ", ".join(map(str, p.choices))
    scalar = not isinstance(p.default, (list, tuple, bool, str))
    if scalar and p.lo is not None and p.hi is not None:
        if isinstance(p.default, int):
            d.integer_range = [IntegerRange(from_value=int(p.lo), to_value=int(p.hi), step=0)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=p.lo, to_value=p.hi, step=0.0)]
    return d


def params_files(argv=None) -> list[str]:
    """The --params-file arguments this process was started with (for error messages)."""
    argv = sys.argv if argv is None else argv
    return [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == "--params-file"]


class LiveParams:
    """The node's parameter values; `version` grows by one with every accepted change, so a
    node applies a live change at its next period by comparing versions."""

    def __init__(self, values: dict):
        self.values = values
        self.version = 0

    def __getitem__(self, name):
        return self.values[name]


def declare(node, specs, check: Callable[[dict], str | None] | None = None) -> LiveParams:
    """Declare every spec on node and return its LiveParams. Raises ConfigError on a bad value.

    `check(values)` is the node's cross-parameter validation: it gets the values as they would
    be after a change and returns a reason to refuse, or None.
    """
    by_name = {p.name: p for p in specs}
    _refuse_unknown(node, by_name)
    values = {}
    for p in specs:
        try:
            param = node.declare_parameter(p.name, p.default, descriptor(p))
        except (InvalidParameterValueException, ParameterException, TypeError) as err:
            raise ConfigError(f"parameter {p.name}: {err}{_where()}") from None
        values[p.name] = param.value
        reason = p.problem(param.value)
        if reason:
            raise ConfigError(reason + _where())
    reason = check(values) if check else None
    if reason:
        raise ConfigError(reason + _where())
    _warn_shadowed(node, values)

    live = LiveParams(values)

    def on_set(params: list[Parameter]) -> SetParametersResult:
        proposed = dict(live.values)
        for prm in params:
            spec = by_name.get(prm.name)
            if spec is None:
                continue  # e.g. use_sim_time: rclpy's own
            reason = spec.problem(prm.value) or spec.live_problem(live.values[prm.name], prm.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            proposed[prm.name] = prm.value
        reason = check(proposed) if check else None
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        live.values = proposed
        live.version += 1
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    _name_undeclared(node)
    return live


def _name_undeclared(node):
    """rclpy's check of a set request (Node._check_undeclared_parameters, Jazzy's rclpy) lists the
    undeclared names from a generator that its any() has already consumed: a client of the
    set_parameters services was told "Invalid access to undeclared parameter(s): []". The node
    gets a check that names them (the first NAMED, each quoted in QUOTE_CHARS at most)."""
    def check(parameter_list):
        if not all(isinstance(p, Parameter) for p in parameter_list):
            raise TypeError(f"parameter must be instance of type {Parameter!r}")
        undeclared = [p.name for p in parameter_list if not node.has_parameter(p.name)]
        if undeclared:
            more = f" and {len(undeclared) - NAMED} more" if len(undeclared) > NAMED else ""
            raise ParameterNotDeclaredException(
                f"{', '.join(map(quote, undeclared[:NAMED]))}{more}: not declared by node /{node.get_name()} "
                f"(`kb_param list /{node.get_name()}` names its parameters)")
    node._check_undeclared_parameters = check


NAMED = 3  # undeclared parameters a refusal names

_PROCESS_NAMES: set = set()  # the parameters some node of this process declares (share_command_line)


def share_command_line(names):
    """In a process of several nodes (kb_composed): `-p NAME:=VALUE` sets NAME on every node that
    declares it (rcl applies -p to all nodes), so a node refuses only a name no node of the
    process declares."""
    _PROCESS_NAMES.update(names)


def _refuse_unknown(node, by_name):
    """A parameter file section or -p naming a parameter this node lacks stops the node."""
    known = set(by_name) | set(ROS_OWN)
    for path in params_files():
        _refuse(node, set(param_file.own_section(param_file.load(path), node.get_name())) - known,
                f" (parameter file: {path})", by_name)
    unknown = set(param_file.cli_overrides(sys.argv)) - known - _PROCESS_NAMES
    if unknown and _PROCESS_NAMES:
        raise ConfigError(f"unknown parameter(s) {', '.join(sorted(unknown))} (command line -p): no node of this "
                          "process declares it")
    _refuse(node, unknown, " (command line -p)", by_name)


def _warn_shadowed(node, values: dict):
    """A -p value the node does not run with (rcl's precedence can give a node's own section of
    a parameter file the last word over -p, which is `/**`): say so, naming the value it got."""
    for name, text in param_file.cli_overrides(sys.argv).items():
        try:
            given = yaml.safe_load(text)
        except yaml.YAMLError:
            continue
        got = values.get(name)
        if name in values and (list(got) if isinstance(got, SEQUENCES) else got) != given:
            node.get_logger().warning(f"-p {name}:={text} is not used: the node runs with {name} = {given_text(got)} "
                                      "from its parameter file, which rcl applied over -p; give the value in a "
                                      "later --params-file")


def _refuse(node, unknown: set, where: str, by_name):
    if unknown:
        raise ConfigError(f"unknown parameter(s) for node {node.get_name()}: {', '.join(sorted(unknown))}{where}; "
                          f"known: {', '.join(sorted(by_name))}")


def _where() -> str:
    files = params_files()
    return f" (parameter file: {', '.join(files)})" if files else ""
