"""Parameter specs of the suite's nodes, free of rclpy so that any engine can read them.

A node's parameters are a tuple of Param; `resolve(specs, overrides)` gives the values a node
would run with (defaults, then the overrides), refusing unknown names and bad values.
"""
from __future__ import annotations

import array
import math
from dataclasses import dataclass
from typing import Any, Callable


SEQUENCES = (list, tuple, array.array)  # rclpy hands double arrays over as array('d')
QUOTE_CHARS = 80  # the longest value an error message quotes in full


def quote(value) -> str:
    """repr(value), cut to QUOTE_CHARS characters with its length said (a refused 5 MB string is
    not echoed whole)."""
    text = given_text(value)
    if len(text) <= QUOTE_CHARS:
        return text
    return f"{text[:QUOTE_CHARS - 20]}... ({len(text)} characters)"


def given_text(value) -> str:
    return repr(list(value)) if isinstance(value, SEQUENCES) else repr(value)


# What rclpy declares on every node (so `kb_param dump` writes them), with the value the suite runs with.
ROS_OWN = {"use_sim_time": False, "start_type_description_service": True}


class ConfigError(Exception):
    """A bad parameter or parameter file: nothing can start. The message says what and where."""


@dataclass(frozen=True)
class Param:
    name: str
    default: Any
    description: str  # say the unit
    lo: float | None = None  # inclusive range for numbers (each element of an array)
    hi: float | None = None
    read_only: bool = False
    choices: tuple = ()
    validate: Callable[[Any], str | None] | None = None  # a further check of the value: a reason, or None
    lower_only: bool = False  # a safety limit: a live change may only lower it (make it stricter)

    def problem(self, value) -> str | None:
        """Why value is not acceptable, or None."""
        if not _same_type(self.default, value):
            return f"{self.name}={quote(value)} has the wrong type: expected {_type_name(self.default)}"
        if self.choices and value not in self.choices:
            return f"{self.name}={quote(value)} is not one of {list(self.choices)}"
        numbers = value if isinstance(value, SEQUENCES) else [value]
        for v in numbers:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                continue
            if not math.isfinite(v):
                return f"{self.name}={quote(value)} must be finite"
            if (self.lo is not None and v < self.lo) or (self.hi is not None and v > self.hi):
                return f"{self.name}={quote(value)} is outside [{self.lo}, {self.hi}]"
        return self.validate(value) if self.validate else None

    def live_problem(self, current, value) -> str | None:
        """Why a live change from current to value is refused (a safety limit loosened), or None."""
        if self.lower_only and value > current:
            return (f"{self.name}={quote(value)} would loosen a safety limit while running ({current!r} now): "
                    "it can only be lowered live; give a higher value in the scenario of a new run")
        return None


def _type_name(value) -> str:
    if isinstance(value, SEQUENCES):
        return "a list of " + (_type_name(value[0]) if value else "values")
    names = {bool: "bool", int: "integer", float: "floating-point number (write 1.0, not 1)", str: "string"}
    return names.get(type(value), type(value).__name__)


def _same_type(default, value) -> bool:
    """ROS 2's rule: a parameter keeps its type; an integer is not a double."""
    if isinstance(default, SEQUENCES):
        return isinstance(value, SEQUENCES) and all(_same_type(default[0], v) for v in value)
    return type(value) is type(default)


def _ros_own(overrides: dict, where: str) -> dict:
    """overrides without rclpy's own parameters, once they are checked: a dumped file loads, and
    a value the suite does not run with is refused rather than ignored."""
    for name, value in ROS_OWN.items():
        if name in overrides and overrides[name] is not value:
            raise ConfigError(f"{name}={quote(overrides[name])} is not supported: the suite runs with {name}: "
                              f"{str(value).lower()} (its nodes stamp every message with the plant's simulated "
                              f"time themselves){where}")
    return {k: v for k, v in overrides.items() if k not in ROS_OWN}


def resolve(specs, overrides: dict, where: str = "") -> dict:
    """Defaults of specs updated by overrides, each checked; raises ConfigError."""
    overrides = _ros_own(overrides, where)
    names = {p.name for p in specs}
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise ConfigError(f"unknown parameter(s) {', '.join(unknown)}{where}; known: {', '.join(sorted(names))}")
    values = {p.name: overrides.get(p.name, p.default) for p in specs}
    for p in specs:
        reason = p.problem(values[p.name])
        if reason:
            raise ConfigError(reason + where)
    return values
