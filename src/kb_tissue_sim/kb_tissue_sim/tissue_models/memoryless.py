"""What the memoryless tissue models share: their force is a function of xc and ẋc at the stamp."""
from __future__ import annotations

import numpy as np

from kb_common.runs import select


class Memoryless:
    """drive(xc, ẋc) is the force itself (0 while xc <= 0: no contact); step keeps it >= 0. Floats
    for one run, (N,) arrays for runs (the model's parameters stacked by kb_common.runs)."""

    def drive(self, x_c: float, x_c_dot: float) -> float:
        inside = x_c > 0.0
        return select(inside, self.force(select(inside, x_c, 0.0), x_c_dot), 0.0)

    def step(self, f: float, drive_0: float, drive_1: float, dt: float) -> float:
        """Exact at the stamp: the force of this period's xc, ẋc, never pulling (unilateral)."""
        return np.maximum(drive_1, 0.0)
