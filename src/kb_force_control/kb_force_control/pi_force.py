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

import numpy as np

from kb_force_control.force_law import ForceInputs, ForceOutput, check_finite_nonnegative

NO_MODEL = np.zeros(3)


@dataclass(frozen=True)
class PIGains:
    kp: float  # m/(N·s)
    ki: float  # m/(N·s²)
    kv: float  # 1/s

    def __post_init__(self):
        check_finite_nonnegative("the PI gains", self.kp, self.ki, self.kv)


class PIForceLaw:
    def __init__(self, gains: PIGains):
        self.gains = gains
        self.reset()

    theta_hat = property(lambda self: NO_MODEL.copy())

    def configure(self, gains: PIGains):
        self.gains = gains

    def reset(self):
        self.integral, self.scale = 0.0, 1.0  # N·s, ∫e dt

    def soften(self, factor: float):
        self.scale *= factor

    def update(self, m: ForceInputs, period: float) -> ForceOutput:
        g = self.gains
        e = m.f_d - m.f_e
        x_c_dot_r = (g.kp * e + g.ki * self.integral) * self.scale
        u = -m.x_t_ddot + g.kv * (x_c_dot_r - (m.x_dot + m.x_t_dot))
        self.integral += period * e
        return ForceOutput(u=u, s=m.f_e_dot - m.f_d_dot, delta_f=-e, theta_hat=NO_MODEL.copy())
