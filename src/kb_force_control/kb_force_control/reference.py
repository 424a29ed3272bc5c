"""The desired contact force Fd(t) and its two derivatives (eq. 26, twice differentiable)."""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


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
