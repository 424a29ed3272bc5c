"""safety.SafetySupervisor over N runs: force limit, latched safe stop (retract, clearance, hold),
saturations; each run's mode, reason and stop time its own (masks over the run axis)."""
from __future__ import annotations

import numpy as np

from kb_force_control.safety import hold_acceleration, hold_point, retract_z

TRACKING, RETRACT, HOLD = 0, 1, 2  # safety.Mode per run


class SafetyBatch:
    def __init__(self, limits: list):
        """limits: the runs' safety.SafetyLimits (checked by their own constructor)."""
        for name in ("force_limit", "release_force", "retract_speed", "u_limit", "wrench_limit", "clearance"):
            setattr(self, name, np.array([getattr(lim, name) for lim in limits], float))
        n = len(limits)
        self.mode = np.full(n, TRACKING)
        self.reason = [""] * n
        self.stop_time = np.full(n, np.nan)  # s, nan until the safe stop latches
        self.hold = np.zeros((n, 3))  # m, the held position (HOLD)

    def keep(self, idx):
        for name in ("force_limit", "release_force", "retract_speed", "u_limit", "wrench_limit", "clearance",
                     "mode", "stop_time", "hold"):
            setattr(self, name, getattr(self, name)[idx])
        self.reason = [self.reason[i] for i in idx]

    @property
    def stopped(self) -> np.ndarray:
        return self.mode != TRACKING

    def trigger(self, t: float, mask: np.ndarray, reason):
        """Latch the safe stop on the runs of mask (the first reason is kept); reason: a str, or
        reason(i) -> str for run i."""
        for i in np.flatnonzero(mask & ~self.stopped):
            self.mode[i], self.stop_time[i] = RETRACT, t
            self.reason[i] = reason if isinstance(reason, str) else reason(i)

    def check_force(self, t: float, f_e: np.ndarray):
        self.trigger(t, f_e > self.force_limit,
                     lambda i: f"contact force {f_e[i]:.3f} N above the limit {self.force_limit[i]:g} N")

    def stop_acceleration(self, p, v_lin, f_e, tissue_p, tissue_track) -> np.ndarray:
        """(N, 5) task acceleration of the safe stop on X, Y, Z (u[:, 3:] the caller's); rows in
        tracking give values the caller drops. tissue_track: the X, Y tissue tracking (N, 2).
        Idempotent within a period (the switch to HOLD happens once)."""
        release = (self.mode == RETRACT) & (f_e < self.release_force)
        if release.any():
            self.hold = np.where(release[:, None], hold_point(p, tissue_p, self.clearance), self.hold)
            self.mode = np.where(release, HOLD, self.mode)
        u = np.zeros((len(f_e), 5))
        retract = self.mode == RETRACT
        held = hold_acceleration(self.hold, p, v_lin)
        u[:, :2] = np.where(retract[:, None], tissue_track, held[:, :2])
        u[:, 2] = np.where(retract, retract_z(v_lin, self.retract_speed), held[:, 2])
        return u

    def saturate_acceleration(self, u: np.ndarray) -> np.ndarray:
        limit = self.u_limit[:, None]
        return np.minimum(np.maximum(u, -limit), limit)

    def translation_scale(self, Mx, bias, u, f_measured) -> np.ndarray:
        """(N,) the largest λ in [0, 1] keeping |Mx·[λ·u_xyz, u_axis] + bias − f| within wrench_limit
        (SafetySupervisor.translation_scale per run, its nan included)."""
        a = np.einsum("nij,nj->ni", Mx[:, :3, 3:], u[:, 3:]) + bias[:, :3] - f_measured
        b = np.einsum("nij,nj->ni", Mx[:, :3, :3], u[:, :3])
        limit2 = self.wrench_limit * self.wrench_limit
        full = a + b
        inside = np.einsum("ni,ni->n", full, full) <= limit2
        bb, ab = np.einsum("ni,ni->n", b, b), np.einsum("ni,ni->n", a, b)
        aa = np.einsum("ni,ni->n", a, a) - limit2
        disc = ab * ab - bb * aa
        with np.errstate(all="ignore"):
            root = np.minimum(np.maximum((-ab + np.sqrt(disc)) / bb, 0.0), 1.0)
        return np.where(inside, 1.0, np.where((bb == 0.0) | (disc < 0.0), 0.0, root))
