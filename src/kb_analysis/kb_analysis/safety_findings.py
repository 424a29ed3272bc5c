"""What a run did against its safety limits (docs/SECURITY.md): the true contact force's peak against
the controller's force_limit, the commanded forces against the wrench limits, the foreign
publishers and the robot guard's stop that the nodes reported on /diagnostics, and the squatters on
the suite's names that kb_run found (its own status there). A run is clean only
when none of these happened and the controller did not stop; a run whose true contact force passed
force_limit is never clean, whatever the diagnostics say (or whether they were recorded).
"""
from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from kb_common.topics import FOREIGN_KEY, SQUATTER_KEY

GUARD_PREFIX = "ROBOT GUARD STOP"  # the plant's "guard" value once its guard latched (kb_tissue_sim.robot_guard)
PLANT = "d2m2_plant"
CONTROLLER = "adaptive_force_controller"
TOLERANCE = 1e-9  # relative: a command at its saturation is not above it
DEFAULT_FORCE_LIMIT = 8.0  # N, the controller's default: for a bag without its parameters (recovered)


@dataclasses.dataclass
class DiagnosticFindings:
    foreign: list[str] = dataclasses.field(default_factory=list)  # each described once, in order seen
    squatters: list[str] = dataclasses.field(default_factory=list)  # the same
    guard_stop: str | None = None  # the plant's first guard stop
    commands_clipped: int | None = None  # the plant's count at its last status

    def scan(self, msg: Any):
        """Take what one DiagnosticArray says."""
        for status in msg.status:
            plant = str(status.name).rstrip("/").split("/")[-1] == PLANT
            for kv in status.values:
                key, value = str(kv.key), str(kv.value)
                for prefix, found in ((FOREIGN_KEY, self.foreign), (SQUATTER_KEY, self.squatters)):
                    if key.startswith(prefix) and value not in found:
                        found.append(value)
                if plant and key == "guard" and value.startswith(GUARD_PREFIX) and self.guard_stop is None:
                    self.guard_stop = value
                if plant and key == "commands clipped" and value.isdigit():
                    self.commands_clipped = max(self.commands_clipped or 0, int(value))


def _limit(node: dict | None, name: str) -> float | None:
    value = (node or {}).get(name)
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def safety_metrics(data, controller: dict | None, plant: dict | None) -> dict[str, Any]:
    """The safety keys of metrics.json; controller, plant: those nodes' parameters in the bag."""
    fe_s = data.series["contact_wrench"]
    fe = fe_s.col("fz")
    i = int(np.nanargmax(fe))
    force_limit = _limit(controller, "force_limit")
    m = {"contact_force_max": float(fe[i]), "contact_force_max_at_s": (int(fe_s.stamp_ns[i]) - data.t0_ns) * 1e-9,
         "force_limit": force_limit or DEFAULT_FORCE_LIMIT,
         "force_limit_source": "parameters" if force_limit else "default (no parameters in the bag)"}
    m["force_limit_exceeded"] = bool(fe[i] > m["force_limit"])
    limits = [x for x in (_limit(controller, "wrench_limit"), _limit(plant, "max_force")) if x is not None]
    cmd = data.series.get("wrench_command")
    if cmd is not None and len(cmd):
        norm = np.sqrt(cmd.col("fx") ** 2 + cmd.col("fy") ** 2 + cmd.col("fz") ** 2)
        m["command_force_max"] = float(np.nanmax(norm))
        m["wrench_limit"] = min(limits) if limits else None
        m["wrench_limit_exceeded"] = bool(limits) and bool(m["command_force_max"] > min(limits) * (1 + TOLERANCE))
    found: DiagnosticFindings = data.findings
    m["commands_clipped"] = found.commands_clipped
    m["foreign_publishers"] = list(found.foreign)
    m["squatters"] = list(found.squatters)
    m["robot_guard_stop"] = found.guard_stop
    problems = safety_problems(m, data.safe_stop is not None)
    m["safety_clean"] = not problems
    m["safety_problems"] = problems
    return m


def safety_problems(m: dict[str, Any], safe_stop: bool) -> list[str]:
    """What makes the run not clean, in words (empty: clean)."""
    out = []
    if m["force_limit_exceeded"]:
        out.append(f"the true contact force reached {m['contact_force_max']:.3f} N at t = "
                   f"{m['contact_force_max_at_s']:.3f} s, above force_limit {m['force_limit']:g} N")
    if m.get("wrench_limit_exceeded"):
        out.append(f"a command of {m['command_force_max']:.1f} N is above the wrench limit {m['wrench_limit']:g} N "
                   "(not the suite's controller: it saturates there)")
    if m.get("commands_clipped"):
        out.append(f"the robot clipped {m['commands_clipped']} command(s) at its own limit")
    out += [f"foreign publisher: {f}" for f in m.get("foreign_publishers") or []]
    out += [f"squatter: {s}" for s in m.get("squatters") or []]
    if m.get("robot_guard_stop"):
        out.append(f"the robot's guard stopped the robot: {m['robot_guard_stop']}")
    if safe_stop:
        out.append("the controller ended in its safe stop")
    return out
