"""kb_sweep's --param and --sample arguments as the suite's parameters: the nodes that get each
one (target), every value typed and checked as the node would check it, the grid of the --param
values and each run's draw of the --sample ones."""
from __future__ import annotations

import itertools
import math

from kb_suite.suite import NODES
from kb_common.spec import SEQUENCES, ConfigError

# parameters that change no figure of an engine run
NOT_SWEPT = {"duration": "the run length is --duration", "realtime": "the engine runs in lock-step",
             "stale_periods": "it acts in real time only, and the engine runs in lock-step",
             "autostart": "the engine has no lifecycle", "frame_id": "it names the messages' frame only",
             "command_timeout": "it is the node pipeline's wall-clock watchdog",
             "wait_for_nodes": "it is the node pipeline's start-up", "run_id": "it is the node pipeline's start-up",
             "record_window": "it is the node pipeline's flow control",
             "tracker_timeout": "it acts in real time only, and the engine runs in lock-step",
             "rt_priority": "it is a node process's scheduling", "cpu_affinity": "it is a node process's scheduling"}


def _owners(name: str) -> list:
    return [n for n in NODES if any(p.name == name for p in n.specs)]


def _param(node, name: str):
    return next(p for p in node.specs if p.name == name)


def target(spec: str) -> tuple[list, str]:
    """NODE.NAME (or NAME, if several nodes share it) -> (the nodes that get it, NAME).

    NAME may hold dots itself (a tissue model's parameter, tissue_sim.kelvin_voigt.stiffness):
    the node is the text before the first dot, node names having none."""
    node_name, dot, name = spec.partition(".")
    if not dot or (not any(n.name == node_name for n in NODES) and _owners(spec)):
        node_name, dot, name = "", "", spec  # NAME alone, or a dotted NAME given without its node
    if name in NOT_SWEPT:
        raise ConfigError(f"{spec} cannot be swept: {NOT_SWEPT[name]}")
    owners = _owners(name)
    if not dot:
        if len(owners) < 2:
            raise ConfigError(f"give {spec!r} as NODE.{name}" + (f" ({owners[0].name}.{name})" if owners else ""))
        return owners, name
    node = next((n for n in NODES if n.name == node_name), None)
    if node is None:
        raise ConfigError(f"{spec}: no node of the suite is called {node_name!r} "
                          f"(nodes: {', '.join(n.name for n in NODES)})")
    if node not in owners:
        raise ConfigError(f"{spec}: node {node_name} has no parameter {name!r} "
                          f"(it has: {', '.join(p.name for p in node.specs)})")
    if len(owners) > 1:
        raise ConfigError(f"{spec}: {name} is shared by {', '.join(n.name for n in owners)}: "
                          f"give it without a node, --param {name} ...")
    return owners, name


KINDS = {bool: "true or false", int: "an integer", float: "a number", str: "a string"}


def typed(spec: str, default, text: str):
    """text as the parameter's type (ROS 2's rule: an integer is not a double)."""
    try:
        if isinstance(default, bool):
            if text.lower() not in ("true", "false"):
                raise ValueError
            return text.lower() == "true"
        if isinstance(default, SEQUENCES):
            raise ConfigError(f"{spec} is a list: set it in a scenario file (--scenario), not on the command line")
        return type(default)(text)
    except ValueError:
        raise ConfigError(f"{spec}={text!r} is not {KINDS[type(default)]}") from None


def _checked(spec: str, param, text: str):
    value = typed(spec, param.default, text)
    reason = param.problem(value)
    if reason:
        raise ConfigError(f"--param {spec}: {reason}")
    return value


def grid(params: list) -> tuple[list, list]:
    """--param lists -> (column names, [(changes, values shown) per point]): every combination, the last
    --param varying fastest."""
    names, axes = [], []
    for spec, *texts in params:
        nodes, name = target(spec)
        if spec in names:
            raise ConfigError(f"--param {spec} is given twice")
        param = _param(nodes[0], name)
        names.append(spec)
        axes.append([(nodes, name, _checked(spec, param, t)) for t in texts])
    return names, [node_changes(combo) for combo in itertools.product(*axes)]


def node_changes(combo) -> tuple[dict, list]:
    """(nodes, name, value) triples -> ({node name: {name: value}}, the values in order)."""
    changes = {}
    for nodes, name, value in combo:
        for node in nodes:
            changes.setdefault(node.name, {})[name] = value
    return changes, [value for *_, value in combo]


def samplers(samples: list, taken: list) -> tuple[list, list]:
    """--sample NODE.NAME LO HI -> (column names, [(nodes, name, lo, hi, type)]), each bound checked."""
    names, out = [], []
    for spec, lo_text, hi_text in samples:
        nodes, name = target(spec)
        if spec in names or spec in taken:
            raise ConfigError(f"--sample {spec} is given twice (or also with --param)")
        param = _param(nodes[0], name)
        if isinstance(param.default, (bool, str)) or isinstance(param.default, SEQUENCES):
            raise ConfigError(f"--sample {spec}: only a number can be sampled, {name} is {KINDS.get(type(param.default), 'a list')}")
        lo, hi = (_checked(spec, param, t) for t in (lo_text, hi_text))
        if not lo <= hi:
            raise ConfigError(f"--sample {spec}: LO {lo_text} is above HI {hi_text}")
        names.append(spec)
        out.append((nodes, name, lo, hi, type(param.default)))
    return names, out


def draw(rng, sampled: list) -> list:
    """One run's sampled values, in --sample order: (nodes, name, value)."""
    values = []
    for nodes, name, lo, hi, kind in sampled:
        u = rng.random()
        values.append((nodes, name, lo + math.floor((hi - lo + 1) * u) if kind is int else float(lo + (hi - lo) * u)))
    return values
