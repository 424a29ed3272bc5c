"""Laws kb_adaptive, kb_fixed and kb_true (kb_adaptive.AdaptiveForceLaw) over N runs: eq. 10-17
with each run's k, a, L, box and θ̂; the regressor is the block's (a str parameter)."""
from __future__ import annotations

import numpy as np

from kb_force_control.force_law import ForceInputs, sliding


class AdaptiveLawBatch:
    def __init__(self, singles: list):
        """singles: the runs' AdaptiveForceLaw objects, fresh (θ̂ projected, k_scale 1)."""
        regressors = {law.gains.regressor for law in singles}
        if len(regressors) != 1:
            raise ValueError("an adaptive law batch holds runs of one regressor")
        self.reference = regressors.pop() == "reference"
        self.k = np.array([law.gains.k for law in singles], float)
        self.a = np.array([law.gains.a for law in singles], float)
        self.L = np.array([law.gains.L for law in singles], float)  # (N, 3)
        self.lo = np.array([law._box[0] for law in singles])
        self.hi = np.array([law._box[1] for law in singles])
        self.theta_hat = np.array([law.theta_hat for law in singles])  # (N, 3)
        self.k_scale = np.ones(len(singles))

    def keep(self, idx):
        for name in ("k", "a", "L", "lo", "hi", "theta_hat", "k_scale"):
            setattr(self, name, getattr(self, name)[idx])

    def soften(self, mask: np.ndarray, factor: np.ndarray):
        self.k_scale = np.where(mask, self.k_scale * factor, self.k_scale)

    def update(self, m: ForceInputs, period: float, active: np.ndarray):
        """m: ForceInputs of (N,) arrays -> (u (N,), θ̂ used (N, 3)); only active runs adapt."""
        q = sliding(m, self.a)
        x_c_dot = m.x_dot + m.x_t_dot
        theta = self.theta_hat
        th1, th2, th3 = theta.T
        u = -m.x_t_ddot - th3 * x_c_dot + th1 * q.f_s_ddot + th2 * q.f_s_dot - self.k * self.k_scale * q.s  # eq. 14
        r1, r2 = (m.f_d_ddot, m.f_d_dot) if self.reference else (q.f_s_ddot, q.f_s_dot)
        s, L = q.s, self.L
        theta_hat_dot = np.stack([-L[:, 0] * s * r1, -L[:, 1] * s * r2, L[:, 2] * s * x_c_dot], axis=1)  # eq. 15-17
        new = np.minimum(np.maximum(theta + period * theta_hat_dot, self.lo), self.hi)
        self.theta_hat = np.where(active[:, None], new, theta)
        return u, theta
