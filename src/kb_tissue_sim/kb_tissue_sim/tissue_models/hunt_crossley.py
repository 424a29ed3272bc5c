"""Hunt-Crossley tissue model: a nonlinear spring and a damping that grows with the indentation.

    F = k·xcⁿ + λ·xcⁿ·ẋc   (xc > 0; F = 0 otherwise; F >= 0)

Memoryless, exact at the period. Defaults: n = 1.5 (Hertzian contact), k and λ chosen so that
at xc = 30 mm the force (3 N) and the damping (λ·xcⁿ, N·s/m) are those of eq. 27's γ·xc + β·ẋc.
"""
from __future__ import annotations

from dataclasses import dataclass

from kb_common.spec import Param
from kb_tissue_sim.tissue_models.first_order import positive
from kb_tissue_sim.tissue_models.memoryless import Memoryless

NAME = "hunt_crossley"
EXPONENT_RANGE = (1.0, 3.0)  # n: linear to strongly stiffening; outside it no soft tissue was reported
PARAMS = (
    Param(f"{NAME}.stiffness", 581.0, "Hunt-Crossley k, N/mⁿ", 1e-6, 1e9, read_only=True),
    Param(f"{NAME}.damping", 5910.0, "Hunt-Crossley λ, N·s/mⁿ⁺¹", 1e-6, 1e9, read_only=True),
    Param(f"{NAME}.exponent", 1.5, "Hunt-Crossley exponent n (dimensionless)", *EXPONENT_RANGE, read_only=True),
)


@dataclass(frozen=True)
class HuntCrossley(Memoryless):
    stiffness: float  # N/mⁿ
    damping: float  # N·s/mⁿ⁺¹
    exponent: float

    def __post_init__(self):
        positive(NAME, stiffness=self.stiffness, damping=self.damping)
        lo, hi = EXPONENT_RANGE
        if not lo <= self.exponent <= hi:
            raise ValueError(f"{NAME} parameter exponent must be in [{lo}, {hi}], got {self.exponent}")

    @classmethod
    def from_values(cls, v: dict) -> "HuntCrossley":
        return cls(v[f"{NAME}.stiffness"], v[f"{NAME}.damping"], v[f"{NAME}.exponent"])

    def force(self, x_c: float, x_c_dot: float) -> float:
        x_n = x_c ** self.exponent
        return self.stiffness * x_n + self.damping * x_n * x_c_dot
