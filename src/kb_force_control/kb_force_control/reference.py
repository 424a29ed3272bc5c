"""The desired contact force Fd(t) and its two derivatives (eq. 26, twice differentiable)."""
from __future__ import annotations

from dataclasses import dataclass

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

    def sample(self, t: float) -> tuple[float, float, float]:
        """(Fd, Ḟd, F̈d) at time t."""
        a = np.asarray(self.amplitudes, float)
        w = np.asarray(self.frequencies, float)
        arg = w * t + np.asarray(self.phases, float)
        s, c = np.sin(arg), np.cos(arg)
        return (float(self.offset + a @ s), float((a * w) @ c), float(-(a * w * w) @ s))
