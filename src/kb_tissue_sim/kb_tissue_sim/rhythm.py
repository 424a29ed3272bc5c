"""A rhythm that is not a metronome: cycles (heartbeats, breaths) of varying length and depth.

Cycle i lasts T_i = T0·(1 + σ·n_i), n_i standard normal (seeded), bounded below at 0.3·T0; an
ectopic (premature) beat, with probability p per cycle, lasts 0.65·T0 and the next one makes up
the rest of the two (a full compensatory pause, as a premature ventricular beat shows on an ECG).
The cycle count c(t) (cycles since t = 0) is exact at each cycle's start, c(τ_i) = i, with a rate
that is continuous: at the start of cycle i the rate is r_i = (1/T_{i−1} + 1/T_i)/2, and across
the cycle (s = (t − τ_i)/T_i in [0, 1))

    ċ = 1/T_i + (r_i − 1/T_i)·(1 − 4s + 3s²) + (r_{i+1} − 1/T_i)·(3s² − 2s)

whose two shape terms integrate to zero over the cycle, so that c(τ_{i+1}) = i + 1. The depth of
cycle i is d_i = 1 + σ_d·m_i, blended into the next by a smoothstep in the cycle's phase.
With σ = p = σ_d = 0 it is the metronome c = t/T0, depth 1.
"""
from __future__ import annotations

import numpy as np

CHUNK = 512  # cycles drawn at a time
ECTOPIC = 0.65  # length of a premature cycle, in T0
SHORTEST = 0.3  # the shortest ordinary cycle, in T0


class Rhythm:
    def __init__(self, period: float, variability: float, seed, ectopic_rate: float = 0.0,
                 depth_variability: float = 0.0):
        self.period = period  # s, T0
        self.variability, self.ectopic_rate, self.depth_variability = variability, ectopic_rate, depth_variability
        self._rng = np.random.default_rng(seed)
        self._lengths = np.empty(0)
        self._depths = np.empty(0)
        self._starts = np.zeros(1)
        self._extend()

    def _extend(self):
        n = self._rng.normal(size=CHUNK)
        ectopic = self._rng.random(CHUNK) < self.ectopic_rate
        depth = 1.0 + self.depth_variability * self._rng.normal(size=CHUNK)
        lengths = self.period * np.maximum(1.0 + self.variability * n, SHORTEST)
        i = 0
        while i < CHUNK - 1:  # a premature beat, then its compensatory pause
            if ectopic[i]:
                lengths[i], lengths[i + 1] = ECTOPIC * self.period, (2 - ECTOPIC) * self.period
                i += 1
            i += 1
        self._lengths = np.concatenate([self._lengths, lengths])
        self._depths = np.concatenate([self._depths, np.maximum(depth, 0.0)])
        self._starts = np.concatenate([[0.0], np.cumsum(self._lengths)])
        inverse = 1.0 / self._lengths
        self._rates = np.concatenate([[inverse[0]], 0.5 * (inverse[:-1] + inverse[1:])])

    def _cycle(self, t: float) -> int:
        while t >= self._starts[-2]:  # keep a next cycle's rate known
            self._extend()
        return int(np.searchsorted(self._starts, t, side="right")) - 1

    def count(self, t: float) -> tuple:
        """(c, ċ, c̈): cycles since t = 0, per s, per s²."""
        i = self._cycle(t)
        length = self._lengths[i]
        s = (t - self._starts[i]) / length
        mean = 1.0 / length
        g0, g1 = self._rates[i] - mean, self._rates[i + 1] - mean
        c = i + s + length * (g0 * (s - 2 * s * s + s ** 3) + g1 * (s ** 3 - s * s))
        c_dot = mean + g0 * (1 - 4 * s + 3 * s * s) + g1 * (3 * s * s - 2 * s)
        c_ddot = (g0 * (6 * s - 4) + g1 * (6 * s - 2)) / length
        return c, c_dot, c_ddot

    def depth(self, c: float, c_dot: float, c_ddot: float) -> tuple:
        """(d, ḋ, d̈) at cycle count c (its rates c_dot, c_ddot): cycle i's depth blended into the next."""
        i = int(np.floor(c))
        u = c - i
        dd = self._depths[i + 1] - self._depths[i]
        s1, s2 = 6 * u - 6 * u * u, 6 - 12 * u
        return self._depths[i] + dd * (3 * u * u - 2 * u ** 3), dd * s1 * c_dot, dd * (s2 * c_dot ** 2 + s1 * c_ddot)
