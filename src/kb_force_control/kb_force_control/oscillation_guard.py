"""Oscillation guard: a growing oscillation of the force loop lowers the law's gain in steps, then stops.

An unstable force-rate loop at 1 kHz oscillates far above the reference's few rad/s: its pair of
eigenvalues leaves the unit circle at about 70 Hz (loop_poles.py), and past that the noise of
k·s, amplified, fills the band up to Nyquist, with a growing amplitude that the saturation of u
then bounds (docs/DEPARTURES.md). The guard watches the second difference of the law's own
command (before saturation), d2[n] = u[n] − 2·u[n−1] + u[n−2] (m/s²; its gain (2·sin(πfT))² is
4 at Nyquist, 0.19 at 70 Hz and 4e-6 at the 2 rad/s of the reference), through its energy over
a short window:

    E[n] = E[n−1] + (d2[n]² − E[n−1])·T/T_w,      rms = √E       (T the period, T_w the window)

Measured in the in-process engine (docs/CONTROL.md): about 3-4 m/s² in the paper scenario with
±0.03 N noise, above 35 m/s² from the first 50 ms with the printed k = 3, and about 9.5 m/s²
there once k is 8 times lower (θ̂1 at its bound 1 with the printed regressor: a·θ̂1 = 0.5 s adds
to k). When rms passes
`threshold` the guard multiplies the law's loop gain by `factor` (law.soften: k of eq. 14 for
the sliding laws) and waits `hold` s for the loop to settle; after `steps` such steps, the next
detection latches the safe stop, which retracts well before the force limit. Every step is in
the controller's status (/diagnostics, and the bag).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from kb_common.runs import select


@dataclass(frozen=True)
class GuardSettings:
    enabled: bool
    window: float  # s, T_w
    threshold: float  # m/s², rms of d2 that counts as an oscillation
    factor: float  # the gain's multiplier per step, in (0, 1)
    steps: int  # gain steps before the safe stop
    hold: float  # s, after a step, before the next judgement

    def __post_init__(self):
        if not (math.isfinite(self.window) and self.window > 0 and math.isfinite(self.threshold)
                and self.threshold > 0 and 0 < self.factor < 1 and self.steps >= 0 and self.hold >= 0):
            raise ValueError("guard: window and threshold > 0, factor in (0, 1), steps and hold >= 0")


class GuardState(NamedTuple):
    """The guard's memory: floats for one run, (N,) arrays for N (kb_common.runs)."""
    energy: float = 0.0  # (m/s²)², E
    steps_taken: int = 0
    last_step_at: float = math.nan  # s; nan: no step yet
    older: float = 0.0  # m/s², u[n−2]
    newer: float = 0.0  # m/s², u[n−1]
    seen: int = 0  # commands seen, up to 2


def observe_step(g: GuardSettings, s: GuardState, t: float, u, period: float):
    """One tracking period's judgement of u: (next state, soften, stop), the energy above with
    d2[n] = u − 2·u[n−1] + u[n−2] once two commands are known; a nan energy counts as an
    oscillation. Floats, or (N,) arrays with g and s stacked (kb_common.runs)."""
    full = s.seen >= 2
    d2 = u - 2.0 * s.newer + s.older
    energy = select(full, s.energy + (d2 * d2 - s.energy) * select(period < g.window, period / g.window, 1.0),
                    s.energy)
    quiet = select(energy ** 0.5 <= g.threshold, True, t - s.last_step_at < g.hold)  # nan: not quiet
    judged = select(quiet, False, g.enabled)
    stop = judged & (s.steps_taken >= g.steps)
    soften = judged & (s.steps_taken < g.steps)
    state = GuardState(energy, s.steps_taken + soften, select(soften, t, s.last_step_at), s.newer, u,
                       s.seen + (s.seen < 2))
    return state, soften, stop


def stop_reason(energy: float, threshold: float, steps_taken: int) -> str:
    """Why the guard stopped a run: its energy, threshold and steps at the stop."""
    return (f"force oscillation (rms of the command's second difference {math.sqrt(energy):.1f} m/s² "
            f"above {threshold:g} m/s²) after {steps_taken} gain step(s)")


class OscillationGuard:
    """observe(t, u, period) once per tracking period -> None, 'soften' or 'stop'."""

    def __init__(self, settings: GuardSettings):
        self.settings = settings
        self.reset()

    def reset(self):
        self.state = GuardState()
        self.stop_reason = ""

    @property
    def steps_taken(self) -> int:
        return self.state.steps_taken

    @property
    def rms(self) -> float:
        return math.sqrt(self.state.energy)

    def summary(self) -> str:
        s = self.state
        if not s.steps_taken:
            return "no gain step"
        gain = self.settings.factor ** s.steps_taken
        return f"{s.steps_taken} gain step(s), gain × {gain:g}, last at t = {s.last_step_at:.3f} s"

    def observe(self, t: float, u: float, period: float) -> str | None:
        self.state, soften, stop = observe_step(self.settings, self.state, t, u, period)
        if stop:
            self.stop_reason = stop_reason(self.state.energy, self.settings.threshold, self.state.steps_taken)
            return "stop"
        return "soften" if soften else None
