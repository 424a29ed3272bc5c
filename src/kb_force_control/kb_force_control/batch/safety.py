"""safety.SafetySupervisor over N runs: its kernels (stop_step, saturate) on the
runs' stacked limits, each run's mode, reason, stop time and held point its own."""
from __future__ import annotations

import numpy as np

from kb_common import runs
from kb_force_control.safety import Mode, force_reason, saturate, stop_step


class SafetyBatch(runs.Runs):
    def __init__(self, limits: list):
        """limits: the runs' safety.SafetyLimits (checked by their own constructor)."""
        self.limits = runs.stack(limits)
        n = len(limits)
        self.mode = np.full(n, Mode.TRACKING)
        self.reason = [""] * n
        self.stop_time = np.full(n, np.nan)  # s, nan until the safe stop latches
        self.hold = np.zeros((n, 3))  # m, each run's held point

    @property
    def stopped(self) -> np.ndarray:
        return self.mode != Mode.TRACKING

    def trigger(self, t: float, mask: np.ndarray, reason):
        """Latch the safe stop on the runs of mask (the first reason is kept); reason: a str, or
        reason(i) -> str for run i."""
        for i in np.flatnonzero(mask & ~self.stopped):
            self.mode[i], self.stop_time[i] = Mode.RETRACT, t
            self.reason[i] = reason if isinstance(reason, str) else reason(i)

    def check_force(self, t: float, f_e: np.ndarray):
        limit = self.limits.force_limit
        self.trigger(t, f_e > limit, lambda i: force_reason(f_e[i], limit[i]))

    def stop_acceleration(self, p, v_lin, f_e, tissue_p, tissue_track) -> np.ndarray:
        """(3, N) task acceleration of the safe stop on X, Y, Z (the vectors (3, N)); runs in
        tracking give values the caller drops. Idempotent within a period."""
        self.mode, hold, u = stop_step(self.limits, self.mode, self.hold.T, p, v_lin, f_e, tissue_p, tissue_track)
        self.hold = hold.T
        return u

    def saturate_acceleration(self, u: np.ndarray) -> np.ndarray:
        return saturate(u, self.limits.u_limit)
