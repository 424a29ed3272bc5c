"""Law kb_identified: eq. 14 with α, β, γ identified online and k scheduled on the force-rate pole.

Identification: eq. 6, Fe = γ·xc + β·ẋc − α·Ḟe, holds for any linear filter H applied to every
signal. With H(s) = 1/(τs + 1) (a state-variable filter), H·ẋc and H·Ḟe are the rates of the
filtered signals: no derivative of the noisy force is needed, and recursive least squares with
exponential forgetting (time constant T_f) fits

    H·Fe = [H·xc, H·ẋc, −H·Ḟe] · (γ, β, α)

whenever Fe has been above id_min_force for 5·τ (the contact is unilateral: eq. 6 does not hold
off the tissue, and the filter holds that for a few τ). The filter starts at 0: Fe = xc = 0 at the
first contact.
(α̂, β̂, γ̂) is projected onto [id_min, id_max] (> 0, a physical tissue), so θ̂ = (α̂/β̂, 1/β̂,
γ̂/β̂) (eq. 9) stays positive.

Control: eq. 14 with that θ̂ (certainty equivalence, no eq. 15-17) and

    k = clip(p*·θ̂1 − θ̂2, 0, k_max)        so that (θ̂2 + k)/θ̂1 = p*, the target pole (rad/s)

The closed loop's fast mode is θ1·ṡ + (θ2 + k)·s = 0 (eq. 20): its pole (θ2 + k)/θ1 must stay
well inside what a 1 kHz loop closed through the force filter holds (docs/CONTROL.md). For the
first id_warmup s, while the fit has too little data, θ̂ = theta_hat_0, k = k_start and a =
a_start (the paper's a): the loop's gain on Ḟe is k + a·θ̂1 (eq. 14 through F̈s), and θ̂1(0) is
20 times the paper's θ1, so a large a would make the start unstable.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kb_force_control.force_law import ForceInputs, ForceOutput, check_finite_nonnegative, sliding
from kb_force_control.kb_adaptive import true_theta

P_SPREAD = 100.0  # initial covariance: (10 × the initial guess)² per parameter
SETTLE = 5.0  # filter time constants after a contact starts before the fit uses it (the filter's
# state carries the off-contact periods, where eq. 6 does not hold, for a few τ)
P_TRACE_MAX = 1e4  # bound of trace(D⁻¹·P): forgetting stops there (no wind-up without excitation)


@dataclass(frozen=True)
class IdentifiedGains:
    a: float  # 1/s
    a_start: float  # 1/s, during the warm-up
    pole: float  # rad/s, p*
    k_max: float  # s
    k_start: float  # s, during the warm-up
    warmup: float  # s
    filter_time: float  # s, τ
    forgetting_time: float  # s, T_f
    min_force: float  # N
    bounds_min: tuple  # (α, β, γ) lower bounds: s, N·s/m, N/m
    bounds_max: tuple

    def __post_init__(self):
        check_finite_nonnegative("a, k_max, k_start, id_warmup, id_min_force", self.a, self.a_start, self.k_max,
                                 self.k_start, self.warmup, self.min_force)
        if not all(v > 0 and math.isfinite(v) for v in (self.pole, self.filter_time, self.forgetting_time)):
            raise ValueError("pole_target, id_filter_time and id_forgetting_time must be finite and > 0")
        if not all(0 < lo < hi for lo, hi in zip(self.bounds_min, self.bounds_max)):
            raise ValueError("id_min must be > 0 and below id_max, element by element")


def tissue_of(theta) -> np.ndarray:
    """(α, β, γ) of θ (eq. 9 inverted): β = 1/θ2, α = θ1/θ2, γ = θ3/θ2."""
    th1, th2, th3 = theta
    return np.array((th1 / th2, 1.0 / th2, th3 / th2))


class IdentifiedForceLaw:
    def __init__(self, gains: IdentifiedGains, theta_hat_0):
        theta = np.asarray(theta_hat_0, float)
        if theta.shape != (3,) or not np.all(np.isfinite(theta)) or theta[1] <= 0:
            raise ValueError(f"theta_hat_0 must be 3 finite numbers with θ̂2 > 0, got {theta_hat_0}")
        self.theta_hat_0 = theta
        self.configure(gains)
        self.reset()

    def configure(self, gains: IdentifiedGains):
        self.gains = gains
        self._lo, self._hi = np.array(gains.bounds_min, float), np.array(gains.bounds_max, float)

    def reset(self):
        self.t, self.k_scale = 0.0, 1.0
        self.theta_hat = self.theta_hat_0.copy()
        p0 = np.clip(tissue_of(self.theta_hat_0)[::-1], self._lo[::-1], self._hi[::-1])  # (γ, β, α)
        self.p = p0
        self._scale = p0 * p0
        self.P = np.diag(P_SPREAD * self._scale)
        self._filtered = np.zeros(2)  # H·(Fe, xc): 0 at first contact, as Fe and xc
        self._contact_time = 0.0  # s in contact (Fe > id_min_force) without a break

    def soften(self, factor: float):
        self.k_scale *= factor

    @property
    def k(self) -> float:
        g = self.gains
        if self.t < g.warmup:
            return g.k_start * self.k_scale
        th1, th2, _ = self.theta_hat
        return min(max(g.pole * th1 - th2, 0.0), g.k_max) * self.k_scale

    def update(self, m: ForceInputs, period: float) -> ForceOutput:
        q = sliding(m, self.gains.a if self.t >= self.gains.warmup else self.gains.a_start)
        th1, th2, th3 = self.theta_hat
        u = -m.x_t_ddot - th3 * (m.x_dot + m.x_t_dot) + th1 * q.f_s_ddot + th2 * q.f_s_dot - self.k * q.s  # eq. 14
        out = ForceOutput(u=u, s=q.s, delta_f=q.delta_f, theta_hat=self.theta_hat.copy())
        self._identify(m.f_e, m.x_c, period)
        self.t += period
        if self.t >= self.gains.warmup:
            gamma, beta, alpha = self.p
            self.theta_hat = np.array(true_theta(alpha, beta, gamma))
        return out

    def _identify(self, f_e: float, x_c: float, period: float):
        """One step of the state-variable filter and, in contact, of the fit. Over the step the
        filtered eq. 6 is integrated: α·ΔH·Fe + T·mean(H·Fe) = γ·T·mean(H·xc) + β·ΔH·xc, divided
        by T (the rates as differences, the values as the step's mean: second-order accurate)."""
        g = self.gains
        z = np.array((f_e, x_c))
        zf = self._filtered
        decay = math.exp(-period / g.filter_time)
        self._filtered = decay * zf + (1.0 - decay) * z
        rates, means = (self._filtered - zf) / period, 0.5 * (self._filtered + zf)  # H·(Ḟe, ẋc), H·(Fe, xc)
        self._contact_time = self._contact_time + period if f_e > g.min_force else 0.0
        if self._contact_time > SETTLE * g.filter_time:
            self._rls(means[0], np.array((means[1], rates[1], -rates[0])), math.exp(-period / g.forgetting_time))

    def _rls(self, y: float, phi: np.ndarray, forget: float):
        P = self.P
        P_phi = P @ phi
        gain = P_phi / (forget + phi @ P_phi)
        self.p = np.clip(self.p + gain * (y - phi @ self.p), self._lo[::-1], self._hi[::-1])
        P = P - np.outer(gain, P_phi)
        P = 0.5 * (P + P.T)  # rounding leaves P a little asymmetric and 1/forget grows that part: keep P symmetric
        if np.sum(np.diag(P) / self._scale) < P_TRACE_MAX:
            P = P / forget
        self.P = P
