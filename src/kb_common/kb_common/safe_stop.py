"""The controller's safe-stop line on /diagnostics, "SAFE STOP since t = T s: REASON": written by
kb_force_control.safety, read back from bags by kb_analysis (no rclpy). One module for both, so
that the reader follows the writer."""
from __future__ import annotations

import re

PREFIX = "SAFE STOP"
_LINE = re.compile(PREFIX + r" since t = (?P<t>\S+) s: (?P<reason>.*)\Z", re.S)


def format_safe_stop(t: float, reason: str) -> str:
    """The line for a stop latched at sim time t (s, written to the ms) for reason."""
    return f"{PREFIX} since t = {t:.3f} s: {reason}"


def parse_safe_stop(message: str) -> tuple[str, str] | None:
    """(t as written, reason) of a safe-stop line; None when message is not in the line's form."""
    match = _LINE.match(message)
    return (match.group("t"), match.group("reason")) if match else None
