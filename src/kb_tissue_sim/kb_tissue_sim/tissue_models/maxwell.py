"""Maxwell tissue model: a spring k and a damper b in series (a viscoelastic fluid).

    F + (b/k)·Ḟ = b·ẋc

Under a constant compression the force relaxes to 0 with time constant b/k; holding a force
needs a steady creep ẋc = F/b. Unilateral: F >= 0. Discretisation: exact at the period for a
drive b·ẋc linear between two stamps (the first-order lag of Kelvin-Boltzmann with γ = 0).
"""
from __future__ import annotations

from dataclasses import dataclass

from kb_common.spec import Param
from kb_tissue_sim.tissue_models.first_order import lag_step, positive

NAME = "maxwell"
PARAMS = (
    Param(f"{NAME}.stiffness", 100.65, "Maxwell spring k, N/m", 1e-6, 1e7, read_only=True),
    Param(f"{NAME}.damping", 2000.0, "Maxwell damper b, N·s/m (relaxation time b/k)", 1e-6, 1e7, read_only=True),
)


@dataclass(frozen=True)
class Maxwell:
    stiffness: float  # N/m
    damping: float  # N·s/m

    def __post_init__(self):
        positive(NAME, stiffness=self.stiffness, damping=self.damping)

    @classmethod
    def from_values(cls, v: dict) -> "Maxwell":
        return cls(v[f"{NAME}.stiffness"], v[f"{NAME}.damping"])

    def drive(self, x_c: float, x_c_dot: float) -> float:
        """b·ẋc, the force the damper alone would give."""
        return self.damping * x_c_dot

    def step(self, f: float, drive_0: float, drive_1: float, dt: float) -> float:
        return lag_step(f, drive_0, drive_1, dt, self.relaxation_time)

    @property
    def relaxation_time(self) -> float:
        """s, the lag's time constant b/k."""
        return self.damping / self.stiffness
