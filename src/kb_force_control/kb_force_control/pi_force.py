"""Law pi: PI force control with motion feed-forward.

The force error sets the compression rate the tool should make, by PI; an inner velocity loop
tracks it, with the tissue's motion fed forward (ẍ = u, ẋc = ẋ + ẋt):

    e = Fd − Fe,   ẋc_r = kp·e + ki·∫e dt                 (m/s)
    u = −ẍt + kv·(ẋc_r − ẋc)                              (m/s²)

No derivative of the force error is used (Ḟe is the noisiest input). The integral is kept while
u is computed from it and advanced after (forward Euler). No tissue model: theta_hat is zeros.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from kb_force_control.force_law import ForceInputs, KernelLaw, check_finite_nonnegative


@dataclass(frozen=True)
class PIGains:
    kp: float  # m/(N·s)
    ki: float  # m/(N·s²)
    kv: float  # 1/s

    def __post_init__(self):
        check_finite_nonnegative("the PI gains", self.kp, self.ki, self.kv)


class PIState(NamedTuple):
    integral: float  # N·s, ∫e dt
    scale: float  # the multiplier of the PI gains (soften)


def step(g: PIGains, state: PIState, m: ForceInputs, period: float):
    """u from the integral, then the integral's Euler step (force_law.KernelLaw.step)."""
    e = m.f_d - m.f_e
    x_c_dot_r = (g.kp * e + g.ki * state.integral) * state.scale
    u = -m.x_t_ddot + g.kv * (x_c_dot_r - (m.x_dot + m.x_t_dot))
    return u, m.f_e_dot - m.f_d_dot, -e, PIState(state.integral + period * e, state.scale)


def no_model(state) -> np.ndarray:
    """θ̂ of a law without a tissue model: zeros, (3,) (or (3, N))."""
    return np.zeros((3, *np.shape(state.scale)))


class PIForceLaw(KernelLaw):
    step, theta_of = staticmethod(step), staticmethod(no_model)

    def __init__(self, gains: PIGains):
        self.gains = gains
        self.reset()

    @property
    def integral(self) -> float:
        return self.state.integral

    def configure(self, gains: PIGains):
        self.gains = gains

    def reset(self):
        self.state = PIState(0.0, 1.0)
