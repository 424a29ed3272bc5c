"""Law elastic_adaptive: the paper's structure on a purely elastic tissue model Fe = ke·xc.

The class of method the paper compares itself with: an adaptive force law that models the tissue
as a spring. With ẍ = u, Fe = ke·xc gives F̈e = ke·(u + ẍt), so with the compliance c = 1/ke

    u = −ẍt + ĉ·F̈s − k·s                         (eq. 14 with θ1 = c, θ2 = θ3 = 0)
    dĉ/dt = −Lc·s·F̈d                              (eq. 15, reference regressor)

s, Ḟs, F̈s as in eq. 10-13. ĉ is projected onto [c_min, c_max] (> 0: a spring's compliance).
A viscoelastic tissue's damping (β·ẋc) and relaxation (α·Ḟe) are outside its model: the law has
no term for the force the tissue's own motion makes (θ3·ẋc of eq. 14).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from kb_common.runs import clip
from kb_force_control.force_law import ForceInputs, KernelLaw, check_finite_nonnegative, sliding


@dataclass(frozen=True)
class ElasticGains:
    k: float  # s, gain on s
    a: float  # 1/s
    L: float  # adaptation gain of ĉ, m·s²/N² per (N/s · N/s²)
    c_0: float  # m/N, initial compliance estimate
    c_min: float  # m/N
    c_max: float  # m/N

    def __post_init__(self):
        check_finite_nonnegative("k, a and L", self.k, self.a, self.L)
        if not 0.0 < self.c_min <= self.c_0 <= self.c_max:
            raise ValueError("the compliance bounds must satisfy 0 < c_min <= c_0 <= c_max")


class ElasticState(NamedTuple):
    c_hat: float  # m/N
    scale: float  # the multiplier of k (soften)


def step(g: ElasticGains, state: ElasticState, m: ForceInputs, period: float):
    """u, then ĉ's Euler step clipped to [c_min, c_max] (force_law.KernelLaw.step)."""
    q = sliding(m, g.a)
    u = -m.x_t_ddot + state.c_hat * q.f_s_ddot - g.k * state.scale * q.s
    c = state.c_hat - period * g.L * q.s * m.f_d_ddot
    return u, q.s, q.delta_f, ElasticState(clip(c, g.c_min, g.c_max), state.scale)


def theta_of(state: ElasticState) -> np.ndarray:
    """Its model in the paper's θ: θ1 = ĉ, θ2 = θ3 = 0."""
    zero = np.zeros_like(state.c_hat)
    return np.array((state.c_hat, zero, zero))


class ElasticAdaptiveLaw(KernelLaw):
    step, theta_of = staticmethod(step), staticmethod(theta_of)

    def __init__(self, gains: ElasticGains):
        self.state = ElasticState(gains.c_0, 1.0)
        self.configure(gains)

    @property
    def c_hat(self) -> float:
        return self.state.c_hat

    def configure(self, gains: ElasticGains):
        self.gains = gains
        self.state = self.state._replace(c_hat=clip(self.state.c_hat, gains.c_min, gains.c_max))

    def reset(self):
        self.state = ElasticState(self.gains.c_0, 1.0)
