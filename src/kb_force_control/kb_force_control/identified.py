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
from operator import attrgetter
from typing import NamedTuple

import numpy as np

from kb_common.runs import clip, dot, matvec, select
from kb_force_control.force_law import ForceInputs, KernelLaw, check_finite_nonnegative, eq14, sliding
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


class IdentifiedState(NamedTuple):
    t: float  # s since the start
    scale: float  # the multiplier of k (soften)
    theta_hat: np.ndarray  # (3,)
    p: np.ndarray  # (3,): the fit's (γ, β, α)
    P: np.ndarray  # (3, 3): its covariance
    p_scale: np.ndarray  # (3,): p0², the units of P's trace bound
    filtered: np.ndarray  # (2,): H·(Fe, xc), 0 at first contact, as Fe and xc
    contact_time: float  # s in contact (Fe > id_min_force) without a break


def k_of(g: IdentifiedGains, state: IdentifiedState):
    """k: k_start in the warm-up, then scheduled on the pole."""
    th1, th2, _ = state.theta_hat
    return select(state.t < g.warmup, g.k_start, clip(g.pole * th1 - th2, 0.0, g.k_max)) * state.scale


def step(g: IdentifiedGains, state: IdentifiedState, m: ForceInputs, period: float):
    """Eq. 14 with θ̂ and the scheduled k, then the fit's step (force_law.KernelLaw.step)."""
    q = sliding(m, select(state.t < g.warmup, g.a_start, g.a))
    th1, th2, th3 = state.theta_hat
    u = eq14(m, q, th1, th2, th3, k_of(g, state))
    filtered, p, P, contact_time = identify(g, state, m.f_e, m.x_c, period)
    t = state.t + period
    gamma, beta, alpha = p
    theta = select(t >= g.warmup, np.array(true_theta(alpha, beta, gamma)), state.theta_hat)
    return u, q.s, q.delta_f, state._replace(t=t, theta_hat=theta, p=p, P=P, filtered=filtered,
                                             contact_time=contact_time)


def identify(g: IdentifiedGains, state: IdentifiedState, f_e, x_c, period: float):
    """One step of the state-variable filter and, in settled contact, of the fit: (filtered, p, P,
    contact time). Over the step the filtered eq. 6 is integrated: α·ΔH·Fe + T·mean(H·Fe) =
    γ·T·mean(H·xc) + β·ΔH·xc, divided by T (the rates as differences, the values as the step's
    mean: second-order accurate)."""
    z, zf = np.array((f_e, x_c)), state.filtered
    decay = np.exp(-period / g.filter_time)
    filtered = decay * zf + (1.0 - decay) * z
    rates, means = (filtered - zf) / period, 0.5 * (filtered + zf)  # H·(Ḟe, ẋc), H·(Fe, xc)
    contact_time = select(f_e > g.min_force, state.contact_time + period, 0.0)
    fit = contact_time > SETTLE * g.filter_time
    p, P = state.p, state.P
    if fit.any() if isinstance(fit, np.ndarray) else fit:
        phi = np.array((means[1], rates[1], -rates[0]))
        p_fit, P_fit = rls(g, state, means[0], phi, np.exp(-period / g.forgetting_time))
        p, P = select(fit, p_fit, p), select(fit, P_fit, P)
    return filtered, p, P, contact_time


def rls(g: IdentifiedGains, state: IdentifiedState, y, phi: np.ndarray, forget):
    """Recursive least squares with forgetting, p projected onto the bounds: (p, P)."""
    P = state.P
    P_phi = matvec(P, phi)
    gain = P_phi / (forget + dot(phi, P_phi))
    p = clip(state.p + gain * (y - dot(phi, state.p)), g.bounds_min[::-1],
             g.bounds_max[::-1])
    P = P - gain[:, None] * P_phi[None, :]
    P = 0.5 * (P + P.swapaxes(0, 1))  # rounding leaves P a little asymmetric and 1/forget grows that part: keep P symmetric
    trace = np.sum(np.diagonal(P, 0, 0, 1) / state.p_scale.T, axis=-1)  # trace(D⁻¹·P); the diagonal comes run-first
    return p, select(trace < P_TRACE_MAX, P / forget, P)


class IdentifiedForceLaw(KernelLaw):
    step, theta_of = staticmethod(step), staticmethod(attrgetter("theta_hat"))

    def __init__(self, gains: IdentifiedGains, theta_hat_0):
        theta = np.asarray(theta_hat_0, float)
        if theta.shape != (3,) or not np.all(np.isfinite(theta)) or theta[1] <= 0:
            raise ValueError(f"theta_hat_0 must be 3 finite numbers with θ̂2 > 0, got {theta_hat_0}")
        self.theta_hat_0 = theta
        self.configure(gains)
        self.reset()

    def configure(self, gains: IdentifiedGains):
        self.gains = gains

    def reset(self):
        lo, hi = np.array(self.gains.bounds_min, float), np.array(self.gains.bounds_max, float)
        p0 = np.clip(tissue_of(self.theta_hat_0)[::-1], lo[::-1], hi[::-1])  # (γ, β, α)
        self.state = IdentifiedState(t=0.0, scale=1.0, theta_hat=self.theta_hat_0.copy(), p=p0,
                                     P=np.diag(P_SPREAD * p0 * p0), p_scale=p0 * p0, filtered=np.zeros(2),
                                     contact_time=0.0)

    p = property(lambda self: self.state.p)  # the fit's (γ, β, α)

    @property
    def k(self) -> float:
        return k_of(self.gains, self.state)
