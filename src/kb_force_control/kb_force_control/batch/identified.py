"""Law kb_identified (identified.IdentifiedForceLaw) over N runs: eq. 14 with θ̂ from each run's
online fit of eq. 6 (state-variable filter, recursive least squares with forgetting, projection
onto [id_min, id_max]) and k scheduled on the force-rate pole; each run's gains and warm-up."""
from __future__ import annotations

import numpy as np

from kb_force_control.force_law import ForceInputs, sliding
from kb_force_control.identified import P_TRACE_MAX, SETTLE

GAINS = ("a", "a_start", "pole", "k_max", "k_start", "warmup", "filter_time", "forgetting_time", "min_force")
STATE = ("t", "k_scale", "theta_hat", "p", "scale", "P", "filtered", "contact_time")


class IdentifiedLawBatch:
    def __init__(self, singles: list):
        """singles: the runs' IdentifiedForceLaw objects, fresh (reset)."""
        for name in GAINS:
            setattr(self, name, np.array([getattr(law.gains, name) for law in singles], float))
        self.lo = np.array([law._lo[::-1] for law in singles])  # bounds of p = (γ, β, α)
        self.hi = np.array([law._hi[::-1] for law in singles])
        self.t, self.k_scale = np.zeros(len(singles)), np.ones(len(singles))
        self.theta_hat = np.array([law.theta_hat for law in singles])
        self.p = np.array([law.p for law in singles])
        self.scale = np.array([law._scale for law in singles])
        self.P = np.array([law.P for law in singles])
        self.filtered = np.zeros((len(singles), 2))  # H·(Fe, xc)
        self.contact_time = np.zeros(len(singles))  # s

    def keep(self, idx):
        for name in (*GAINS, "lo", "hi", *STATE):
            setattr(self, name, getattr(self, name)[idx])

    def soften(self, mask: np.ndarray, factor: np.ndarray):
        self.k_scale = np.where(mask, self.k_scale * factor, self.k_scale)

    def update(self, m: ForceInputs, period: float, active: np.ndarray):
        """m: ForceInputs of (N,) arrays -> (u (N,), θ̂ used (N, 3)); only active runs identify."""
        warm = self.t < self.warmup
        q = sliding(m, np.where(warm, self.a_start, self.a))
        theta = self.theta_hat
        th1, th2, th3 = theta.T
        k = np.where(warm, self.k_start, np.minimum(np.maximum(self.pole * th1 - th2, 0.0), self.k_max)) * self.k_scale
        u = -m.x_t_ddot - th3 * (m.x_dot + m.x_t_dot) + th1 * q.f_s_ddot + th2 * q.f_s_dot - k * q.s  # eq. 14
        self._identify(m.f_e, m.x_c, period, active)
        self.t = np.where(active, self.t + period, self.t)
        gamma, beta, alpha = self.p.T
        ready = (active & (self.t >= self.warmup))[:, None]
        self.theta_hat = np.where(ready, np.stack((alpha / beta, 1.0 / beta, gamma / beta), axis=1), theta)  # eq. 9
        return u, theta

    def _identify(self, f_e, x_c, period: float, active):
        """IdentifiedForceLaw._identify per run: the filter's step, and in settled contact the fit's."""
        z = np.stack((f_e, x_c), axis=1)
        zf = self.filtered
        decay = np.exp(-period / self.filter_time)[:, None]
        filtered = decay * zf + (1.0 - decay) * z
        rates, means = (filtered - zf) / period, 0.5 * (filtered + zf)  # H·(Ḟe, ẋc), H·(Fe, xc)
        self.filtered = np.where(active[:, None], filtered, zf)
        contact = np.where(f_e > self.min_force, self.contact_time + period, 0.0)
        self.contact_time = np.where(active, contact, self.contact_time)
        fit = active & (self.contact_time > SETTLE * self.filter_time)
        if fit.any():
            phi = np.stack((means[:, 1], rates[:, 1], -rates[:, 0]), axis=1)
            self._rls(means[:, 0], phi, np.exp(-period / self.forgetting_time), fit)

    def _rls(self, y, phi, forget, fit):
        P = self.P
        P_phi = np.einsum("nij,nj->ni", P, phi)
        gain = P_phi / (forget + np.einsum("ni,ni->n", phi, P_phi))[:, None]
        p = np.minimum(np.maximum(self.p + gain * (y - np.einsum("ni,ni->n", phi, self.p))[:, None], self.lo), self.hi)
        P = P - gain[:, :, None] * P_phi[:, None, :]
        P = 0.5 * (P + P.transpose(0, 2, 1))  # as the single law: P kept symmetric
        diag = np.einsum("nii->ni", P)
        P = np.where((np.sum(diag / self.scale, axis=1) < P_TRACE_MAX)[:, None, None], P / forget[:, None, None], P)
        self.p = np.where(fit[:, None], p, self.p)
        self.P = np.where(fit[:, None, None], P, self.P)
