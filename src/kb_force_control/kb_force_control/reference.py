"""The desired contact force Fd(t) and its two exact derivatives (force_reference.profile).

multisine (eq. 26, the default), steps (levels held, smoothed edges) and random (band-limited,
seeded, within bounds): each is twice differentiable, so Ḟd and F̈d are exact, as eq. 11-14 need.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

PROFILES = ("multisine", "steps", "random")  # force_reference.profile, the default first


@dataclass(frozen=True)
class ForceReference:
    """Fd(t) = offset + Σ_i A_i·sin(ω_i·t + φ_i); paper: 3 + 1.2 sin 1.5t + 0.5 sin t + 0.8 sin 2t."""
    offset: float  # N
    amplitudes: tuple  # N
    frequencies: tuple  # rad/s
    phases: tuple  # rad

    def __post_init__(self):
        if not len(self.amplitudes) == len(self.frequencies) == len(self.phases):
            raise ValueError("reference amplitudes, frequencies and phases must have the same length")

    @cached_property
    def _terms(self):
        """Amplitudes, frequencies and phases as arrays, and the amplitudes of Ḟd and F̈d."""
        a, w = np.array(self.amplitudes, float), np.array(self.frequencies, float)
        return a, w, np.array(self.phases, float), a * w, -(a * w * w)

    def sample(self, t: float) -> tuple[float, float, float]:
        """(Fd, Ḟd, F̈d) at time t."""
        a, w, phase, a_dot, a_ddot = self._terms
        arg = w * t + phase
        s = np.sin(arg)
        return (float(self.offset + a @ s), float(a_dot @ np.cos(arg)), float(a_ddot @ s))


@dataclass(frozen=True)
class StepsReference:
    """Fd holds each of `levels` for `hold` s, then moves to the next over `edge` s, cycling.

    An edge from level a to b is a + (b − a)·S(τ), τ = (t − t_edge)/edge in [0, 1], with the
    quintic S = 10τ³ − 15τ⁴ + 6τ⁵: S' and S'' vanish at both ends, so Fd, Ḟd and F̈d are continuous.
    """
    levels: tuple  # N
    hold: float  # s
    edge: float  # s

    def __post_init__(self):
        if len(self.levels) < 1 or not (self.hold > 0 and self.edge > 0):
            raise ValueError("steps reference: at least one level, hold > 0 s and edge > 0 s")

    def sample(self, t: float) -> tuple[float, float, float]:
        cycle = self.hold + self.edge
        k, within = divmod(max(t, 0.0), cycle)
        n = len(self.levels)
        a, b = self.levels[int(k) % n], self.levels[(int(k) + 1) % n]
        if within < self.hold:
            return float(a), 0.0, 0.0
        tau = (within - self.hold) / self.edge
        s = tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)
        s_dot = 30 * tau ** 2 * (1 - tau) ** 2 / self.edge
        s_ddot = 60 * tau * (1 - tau) * (1 - 2 * tau) / self.edge ** 2
        d = b - a
        return float(a + d * s), float(d * s_dot), float(d * s_ddot)


def random_reference(bounds: tuple, bandwidth: float, components: int, seed: int) -> ForceReference:
    """A band-limited random Fd within bounds (N): `components` sinusoids of frequencies uniform in
    (0, bandwidth] rad/s and random phases about the middle of the bounds, their amplitudes
    (random weights) summing to half the bounds' width, so that Fd never leaves them. Seeded."""
    lo, hi = bounds
    if not lo < hi or components < 1 or not bandwidth > 0:
        raise ValueError("random reference: bounds [lo, hi] with lo < hi, components >= 1, bandwidth > 0")
    rng = np.random.default_rng(seed)
    weights = rng.uniform(0.5, 1.0, components)
    frequencies = bandwidth * (1.0 - rng.random(components))  # in (0, bandwidth]
    phases = rng.uniform(-np.pi, np.pi, components)
    amplitudes = weights / weights.sum() * (hi - lo) / 2
    return ForceReference((lo + hi) / 2, tuple(amplitudes), tuple(frequencies), tuple(phases))
