"""What the memoryless tissue models share: their force is a function of xc and ẋc at the stamp."""
from __future__ import annotations


class Memoryless:
    """drive(xc, ẋc) is the force itself (0 while xc <= 0: no contact); step keeps it >= 0."""

    def drive(self, x_c: float, x_c_dot: float) -> float:
        return self.force(x_c, x_c_dot) if x_c > 0.0 else 0.0

    def step(self, f: float, drive_0: float, drive_1: float, dt: float) -> float:
        """Exact at the stamp: the force of this period's xc, ẋc, never pulling (unilateral)."""
        return max(drive_1, 0.0)
