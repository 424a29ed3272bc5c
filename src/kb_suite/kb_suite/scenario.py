"""A run's plan: the scenario file checked against every node's parameters before anything starts."""
from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from kb_common import param_file
from kb_common.spec import ConfigError, quote, resolve
from kb_suite.suite import CONTROLLER, NODES
from kb_force_control.config import check_reference_limit
from kb_force_control.laws import LAW_NAMES, TRUE_TISSUE
from kb_force_control.config import TISSUE_FILTER_HZ
from kb_tissue_sim.config import tracker_exact

CONFIG_DIR = Path(str(resources.files("kb_suite") / "config"))  # package data (setup.py)
FIXED = ("L1", "L2", "L3")  # the adaptation gains, which the paper's fixed run does not use
PAPER_RUNS = {"fixed": "kb_fixed", "adaptive": "kb_adaptive"}  # the paper's two runs (Fig. 6, 7) by their laws
CONTROLLERS = (*PAPER_RUNS, *LAW_NAMES)  # what a plan's controller may be besides None (the scenario's law)


def find_scenario(name: str) -> Path:
    """A path, or the name of a file in config/ (with or without .yaml)."""
    for candidate in (Path(name), CONFIG_DIR / name, CONFIG_DIR / f"{name}.yaml"):
        try:
            if candidate.is_file():
                return candidate.resolve()
        except OSError:  # e.g. a name longer than a path may be
            continue
    known = ", ".join(sorted(p.stem for p in CONFIG_DIR.glob("*.yaml")))
    raise ConfigError(f"unknown scenario {quote(name)}: no such file, and not in {CONFIG_DIR} (known: {known})")


@dataclass
class Plan:
    scenario: Path
    controller: str  # fixed | adaptive (the paper's runs), a law's name, or the scenario's law
    overrides: dict = field(default_factory=dict)  # node -> {param: value} set by the runner
    values: dict = field(default_factory=dict)  # node -> every parameter as the node will run
    given: dict = field(default_factory=dict)  # node -> names the file or the runner set

    @property
    def duration(self) -> float:
        return self.values["d2m2_plant"]["duration"]

    @property
    def rate(self) -> float:
        return self.values["d2m2_plant"]["control_rate"]

    @property
    def realtime(self) -> bool:
        return self.values["d2m2_plant"]["realtime"]


def _check_given(node, given: dict):
    """A bad value given on top of the scenario (--duration, a study's value) is named as such,
    not blamed on the file."""
    specs = {p.name: p for p in node.specs}
    for name, value in given.items():
        reason = specs[name].problem(value) if name in specs else None
        if reason:
            raise ConfigError(f"{reason} (node {node.name}, given on the command line)")


def make_plan(scenario: str, controller: str | None = None, duration=None, rate=None, seed=None, realtime=None,
              changes: dict | None = None) -> Plan:
    """The scenario's values for every node, with the run-wide arguments and `changes` (node ->
    {parameter: value}, e.g. one point of a study) on top, each checked as the node would.
    controller: None runs the scenario's law; fixed / adaptive the paper's laws kb_fixed /
    kb_adaptive (kb_run --controller, kb_demo); a law's name that law."""
    path = find_scenario(scenario)
    sections = param_file.load(str(path))
    names = {n.name for n in NODES}
    strays = sorted(s for s in sections if s != param_file.WILDCARD and s.lstrip("/") not in names)
    if strays:
        raise ConfigError(f"{path}: no node of the suite is called {', '.join(strays)} "
                          f"(nodes: {', '.join(sorted(names))})")
    changes = changes or {}
    unknown = sorted(set(changes) - names)
    if unknown:
        raise ConfigError(f"no node of the suite is called {', '.join(unknown)} (nodes: {', '.join(sorted(names))})")
    if controller is not None and controller not in CONTROLLERS:
        raise ConfigError(f"unknown controller '{controller}' (known: {', '.join(CONTROLLERS)})")
    if controller is not None and "law" in changes.get(CONTROLLER, {}):
        raise ConfigError(f"the law is given twice: by the controller '{controller}' and as {CONTROLLER}.law")
    if controller == "fixed" and set(changes.get(CONTROLLER, {})) & set(FIXED):
        raise ConfigError(f"the fixed controller does not adapt ({', '.join(FIXED)} unused): use the adaptive one "
                          "to change them")
    plan = Plan(scenario=path, controller=controller)
    run_wide = {"duration": duration, "control_rate": rate, "seed": seed, "realtime": realtime}
    for node in NODES:
        known = {p.name for p in node.specs}
        given = param_file.for_node(sections, node.name)
        own = param_file.own_section(sections, node.name)
        file_values = {k: v for k, v in given.items() if k in known or k in own}
        extra = {k: v for k, v in run_wide.items() if v is not None and k in known}
        extra.update(changes.get(node.name, {}))
        if node.name == CONTROLLER and controller is not None:
            extra["law"] = PAPER_RUNS.get(controller, controller)
        if node.name == CONTROLLER and "tissue_filter_bandwidth" not in {**file_values, **extra} and \
                not tracker_exact(plan.values["tissue_sim"]):
            extra["tissue_filter_bandwidth"] = TISSUE_FILTER_HZ  # the tracker gives no derivatives: estimate them
        if "autostart" in known:
            extra["autostart"] = False  # the runner drives the lifecycle of managed nodes
        _check_given(node, extra)
        values = resolve(node.specs, {**file_values, **extra}, f" (node {node.name}, {path})")
        reason = node.check(values) if node.check else None
        if reason:
            given = "with the values given on the command line" if changes.get(node.name) else path
            raise ConfigError(f"{reason} (node {node.name}, {given})")
        if node.name == "d2m2_plant" and round(values["duration"] * values["control_rate"]) < 1:
            raise ConfigError(f"a run needs at least one period: a duration >= 1/control_rate = "
                              f"{1.0 / values['control_rate']:g} s (--duration or d2m2_plant.duration)")
        plan.overrides[node.name] = extra
        plan.values[node.name] = values
        plan.given[node.name] = set(file_values) | set(extra)
    plan.controller = controller or plan.values[CONTROLLER]["law"]
    _true_tissue_from_world(plan)
    reason = check_reference_limit(plan.values["force_reference"], plan.values[CONTROLLER])
    if reason:
        raise ConfigError(f"{reason} (nodes force_reference and {CONTROLLER}, {path})")
    return plan


def _true_tissue_from_world(plan: Plan):
    """Law kb_true: the tissue parameters it is not given are the simulated tissue's (tissue_sim's
    alpha, beta, gamma), so the ideal law follows a study that varies the tissue."""
    values = plan.values[CONTROLLER]
    if values["law"] != "kb_true":
        return
    for name in TRUE_TISSUE:
        if name not in plan.given[CONTROLLER]:
            values[name] = plan.overrides[CONTROLLER][name] = plan.values["tissue_sim"][name.removeprefix("tissue_")]
