"""Elastic tissue model: a spring alone.

    F = k·xc   (xc > 0; F = 0 otherwise)

Memoryless, exact at the period.
"""
from __future__ import annotations

from dataclasses import dataclass

from kb_common.spec import Param
from kb_tissue_sim.tissue_models.first_order import positive
from kb_tissue_sim.tissue_models.memoryless import Memoryless

NAME = "elastic"
PARAMS = (Param(f"{NAME}.stiffness", 100.65, "elastic spring k, N/m", 1e-6, 1e7, read_only=True),)


@dataclass(frozen=True)
class Elastic(Memoryless):
    stiffness: float  # N/m

    def __post_init__(self):
        positive(NAME, stiffness=self.stiffness)

    @classmethod
    def from_values(cls, v: dict) -> "Elastic":
        return cls(v[f"{NAME}.stiffness"])

    def force(self, x_c: float, x_c_dot: float) -> float:
        return self.stiffness * x_c
