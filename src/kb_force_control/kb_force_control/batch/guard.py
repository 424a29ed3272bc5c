"""oscillation_guard.OscillationGuard over N runs: the energy of the law's second difference per
run, its gain steps and its stop (the single's comparisons, so a nan energy acts as there)."""
from __future__ import annotations

import numpy as np


class GuardBatch:
    FIELDS = ("enabled", "window", "threshold", "factor", "steps", "hold")

    def __init__(self, settings: list):
        """settings: the runs' oscillation_guard.GuardSettings (checked by their constructor)."""
        for name in self.FIELDS:
            setattr(self, name, np.array([getattr(s, name) for s in settings]))
        n = len(settings)
        self.energy, self.steps_taken = np.zeros(n), np.zeros(n, int)
        self.last_step_at = np.full(n, np.nan)  # s; nan: no step yet
        self.last = np.zeros((n, 2))  # the two previous commands, m/s²
        self.seen = np.zeros(n, int)  # commands in `last` (up to 2)
        self.stop_reason = [""] * n

    def keep(self, idx):
        for name in (*self.FIELDS, "energy", "steps_taken", "last_step_at", "last", "seen"):
            setattr(self, name, getattr(self, name)[idx])
        self.stop_reason = [self.stop_reason[i] for i in idx]

    def observe(self, t: float, u: np.ndarray, period: float, active: np.ndarray):
        """The runs of `active` see their law's u; returns the masks (soften, stop)."""
        full = active & (self.seen == 2)
        with np.errstate(all="ignore"):
            d2 = u - 2.0 * self.last[:, 1] + self.last[:, 0]
            energy = self.energy + (d2 * d2 - self.energy) * np.minimum(period / self.window, 1.0)
        self.energy = np.where(full, energy, self.energy)
        filling = active & (self.seen < 2)
        rows = np.arange(len(u))
        self.last[rows[full], 0] = self.last[rows[full], 1]
        self.last[rows[full], 1] = u[full]
        self.last[rows[filling], self.seen[filling]] = u[filling]
        self.seen = np.where(filling, self.seen + 1, self.seen)
        rms = np.sqrt(self.energy)
        judged = active & self.enabled & ~(rms <= self.threshold) & ~(t - self.last_step_at < self.hold)
        stop = judged & (self.steps_taken >= self.steps)
        soften = judged & ~stop
        for i in np.flatnonzero(stop):
            self.stop_reason[i] = (f"force oscillation (rms of the command's second difference {rms[i]:.1f} m/s² "
                                   f"above {self.threshold[i]:g} m/s²) after {self.steps_taken[i]} gain step(s)")
        self.steps_taken = np.where(soften, self.steps_taken + 1, self.steps_taken)
        self.last_step_at = np.where(soften, t, self.last_step_at)
        return soften, stop
