"""Kelvin-Boltzmann tissue model (eq. 1, 6): a spring k1 in series with (spring k2 || damper b).

    Fe = gamma·xc + beta·ẋc − alpha·Ḟe,   alpha = b/(k1+k2), beta = b·k2/(k1+k2), gamma = k1·k2/(k1+k2)

xc is the compression of the tissue along the inward contact normal (xc = x + xt, eq. 1).
The contact is unilateral: the tissue can push the tool, never pull it (Fe >= 0).
Discretisation: exact at the period for a drive γ·xc + β·ẋc linear between two stamps.
"""
from __future__ import annotations

from dataclasses import dataclass

from kb_common.spec import Param
from kb_tissue_sim.tissue_models.first_order import lag_step, positive

NAME = "kelvin_boltzmann"
PARAMS = (
    Param("alpha", 0.0567, "Kelvin-Boltzmann α = b/(k1+k2), s (eq. 6, 27)", 1e-6, 100.0, read_only=True),
    Param("beta", 30.705, "Kelvin-Boltzmann β = b·k2/(k1+k2), N·s/m (eq. 6, 27)", 1e-6, 1e6, read_only=True),
    Param("gamma", 100.65, "Kelvin-Boltzmann γ = k1·k2/(k1+k2), N/m (eq. 6, 27)", 1e-6, 1e7, read_only=True),
)


@dataclass(frozen=True)
class KelvinBoltzmann:
    alpha: float  # s
    beta: float  # N·s/m
    gamma: float  # N/m

    def __post_init__(self):
        positive("tissue", alpha=self.alpha, beta=self.beta, gamma=self.gamma)

    @classmethod
    def from_values(cls, v: dict) -> "KelvinBoltzmann":
        return cls(alpha=v["alpha"], beta=v["beta"], gamma=v["gamma"])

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
        """Fe after dt: exact solution of α·Ḟe + Fe = g(t) for g linear from drive_0 to drive_1, >= 0."""
        return lag_step(f_e, drive_0, drive_1, dt, self.relaxation_time)

    @property
    def relaxation_time(self) -> float:
        """s, the lag's time constant α (eq. 6)."""
        return self.alpha
