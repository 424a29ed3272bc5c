"""Kelvin-Voigt tissue model: a spring k parallel to a damper b.

    F = k·xc + b·ẋc   (xc > 0; F = 0 otherwise; F >= 0: a fast retract does not pull)

Memoryless, exact at the period. Eq. 6 with α = 0: the structure the controller assumes,
without the force-rate term.
"""
from __future__ import annotations

from dataclasses import dataclass

from kb_common.spec import Param
from kb_tissue_sim.tissue_models.first_order import positive
from kb_tissue_sim.tissue_models.memoryless import Memoryless

NAME = "kelvin_voigt"
PARAMS = (
    Param(f"{NAME}.stiffness", 100.65, "Kelvin-Voigt spring k, N/m", 1e-6, 1e7, read_only=True),
    Param(f"{NAME}.damping", 30.705, "Kelvin-Voigt damper b, N·s/m", 1e-6, 1e6, read_only=True),
)


@dataclass(frozen=True)
class KelvinVoigt(Memoryless):
    stiffness: float  # N/m
    damping: float  # N·s/m

    def __post_init__(self):
        positive(NAME, stiffness=self.stiffness, damping=self.damping)

    @classmethod
    def from_values(cls, v: dict) -> "KelvinVoigt":
        return cls(v[f"{NAME}.stiffness"], v[f"{NAME}.damping"])

    def force(self, x_c: float, x_c_dot: float) -> float:
        return self.stiffness * x_c + self.damping * x_c_dot
