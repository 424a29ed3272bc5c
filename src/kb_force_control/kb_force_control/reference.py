"""The desired contact force Fd(t) and its two exact derivatives (force_reference.profile).

multisine (eq. 26, the default), steps (levels held, smoothed edges) and random (band-limited,
seeded, within bounds): each is twice differentiable, so Ḟd and F̈d are exact, as eq. 11-14 need.
"""
from __future__ import annotations

import operator
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from kb_common.runs import pick, select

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
    def terms(self) -> "Sinusoids":
        a, w = np.array(self.amplitudes, float), np.array(self.frequencies, float)
        return Sinusoids(float(self.offset), a, w, np.array(self.phases, float), a * w, -(a * w * w))

    def sample(self, t: float) -> tuple[float, float, float]:
        """(Fd, Ḟd, F̈d) at time t."""
        f_d, f_d_dot, f_d_ddot = sinusoids(self.terms, t)
        return float(f_d), float(f_d_dot), float(f_d_ddot)


class Sinusoids(NamedTuple):
    """Fd = offset + Σ A_i·sin(ω_i·t + φ_i) as arrays (K,) (or (K, N): kb_common.runs)."""
    offset: float  # N
    a: np.ndarray  # N, the amplitudes A_i
    w: np.ndarray  # rad/s
    phase: np.ndarray  # rad
    a_dot: np.ndarray  # A_i·ω_i: the amplitudes of Ḟd
    a_ddot: np.ndarray  # −A_i·ω_i²: of F̈d


def sinusoids(x: Sinusoids, t: float, dot=operator.matmul) -> tuple:
    """(Fd, Ḟd, F̈d) at t (eq. 26), of one profile or of N (dot: kb_common.runs.dot for N)."""
    offset, a, w, phase, a_dot, a_ddot = x
    arg = w * t + phase
    s = np.sin(arg)
    return offset + dot(a, s), dot(a_dot, np.cos(arg)), dot(a_ddot, s)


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
        f_d, f_d_dot, f_d_ddot = steps(self, len(self.levels), t)
        return float(f_d), float(f_d_dot), float(f_d_ddot)


def steps(x: StepsReference, count, t: float) -> tuple:
    """(Fd, Ḟd, F̈d) at t of a StepsReference, or of N stacked (kb_common.runs: levels (K, N),
    count (N,) each run's number of levels, which it cycles through)."""
    k, within = divmod(max(t, 0.0), x.hold + x.edge)  # Python's divmod (numpy's for N)
    a, b = pick(x.levels, k % count), pick(x.levels, (k + 1) % count)
    f_d, f_d_dot, f_d_ddot = quintic_edge(a, b, (within - x.hold) / x.edge, x.edge)
    held = within < x.hold
    return select(held, a, f_d), select(held, 0.0, f_d_dot), select(held, 0.0, f_d_ddot)


def quintic_edge(a, b, tau, edge) -> tuple:
    """(Fd, Ḟd, F̈d) on the edge from level a to b (N) of `edge` s, at τ in [0, 1] of it:
    a + (b − a)·S(τ), S = 10τ³ − 15τ⁴ + 6τ⁵; floats or (N,) arrays."""
    s = tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)
    s_dot = 30 * tau ** 2 * (1 - tau) ** 2 / edge
    s_ddot = 60 * tau * (1 - tau) * (1 - 2 * tau) / edge ** 2
    d = b - a
    return a + d * s, d * s_dot, d * s_ddot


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
