"""Kelvin-Boltzmann tissue model (eq. 1, 6): a spring k1 in series with (spring k2 || damper b).

    Fe = gamma·xc + beta·ẋc − alpha·Ḟe,   alpha = b/(k1+k2), beta = b·k2/(k1+k2), gamma = k1·k2/(k1+k2)

xc is the compression of the tissue along the inward contact normal (xc = x + xt, eq. 1).
The contact is unilateral: the tissue can push the tool, never pull it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class KelvinBoltzmann:
    alpha: float  # s
    beta: float  # N·s/m
    gamma: float  # N/m

    def __post_init__(self):
        for name in ("alpha", "beta", "gamma"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"tissue parameter {name} must be finite and > 0, got {value}")

    @classmethod
    def from_springs(cls, k1: float, k2: float, b: float) -> "KelvinBoltzmann":
        """Eq. 6 from the spring-damper elements of eq. 1."""
        return cls(alpha=b / (k1 + k2), beta=b * k2 / (k1 + k2), gamma=k1 * k2 / (k1 + k2))

    @property
    def theta(self) -> tuple[float, float, float]:
        """The true parameters the controller estimates (eq. 9): θ1 = α/β, θ2 = 1/β, θ3 = γ/β."""
        return self.alpha / self.beta, 1.0 / self.beta, self.gamma / self.beta

    def drive(self, x_c: float, x_c_dot: float) -> float:
        """The static part γ·xc + β·ẋc that Fe relaxes to with time constant α (eq. 6)."""
        return self.gamma * x_c + self.beta * x_c_dot

    def force_rate(self, f_e: float, x_c: float, x_c_dot: float) -> float:
        """Ḟe from eq. 6."""
        return (self.drive(x_c, x_c_dot) - f_e) / self.alpha

    def step(self, f_e: float, drive_0: float, drive_1: float, dt: float) -> float:
        """Fe after dt: exact solution of α·Ḟe + Fe = g(t) for g linear from drive_0 to drive_1.

        Clamped at 0: the tool leaving the tissue feels no force (unilateral contact).
        """
        decay = math.exp(-dt / self.alpha)
        slope_lag = self.alpha * (drive_1 - drive_0) / dt
        f_next = drive_1 - slope_lag + (f_e - drive_0 + slope_lag) * decay
        return max(f_next, 0.0)
