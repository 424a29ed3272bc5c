"""Law impedance: position-based impedance (admittance) force control with motion feed-forward.

As ros2_controllers' admittance_controller: the force error drives a virtual mass-spring-damper
whose position offsets the tool's reference, and a position loop tracks that reference; here the
reference follows the tissue (motion feed-forward) plus the admittance's compression xa:

    m_a·ẍa + d_a·ẋa + k_a·xa = Fd − Fe                 (admittance, xa = desired compression, m)
    u = ẍa − ẍt + kd·(ẋa − ẋc) + kp·(xa − xc)          (x_ref = xa − xt tracked by PD, ẍ = u)

With k_a = 0 the admittance integrates the force error (no steady-state error on a constant Fd).
The admittance state is advanced by semi-implicit Euler each period. It has no tissue model:
theta_hat is zeros.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from kb_force_control.force_law import ForceInputs, KernelLaw, check_finite_nonnegative
from kb_force_control.pi_force import no_model


@dataclass(frozen=True)
class AdmittanceGains:
    mass: float  # kg, m_a
    damping: float  # N·s/m, d_a
    stiffness: float  # N/m, k_a
    kp: float  # 1/s², position loop
    kd: float  # 1/s

    def __post_init__(self):
        check_finite_nonnegative("the admittance and position gains", self.damping, self.stiffness, self.kp, self.kd)
        if not (np.isfinite(self.mass) and self.mass > 0):
            raise ValueError("the admittance mass must be finite and > 0")


class AdmittanceState(NamedTuple):
    x_a: float  # m, the admittance's compression
    x_a_dot: float  # m/s
    scale: float  # soften: 1/m_a's multiplier (a heavier admittance: the crossover falls with 1/m_a)


def step(g: AdmittanceGains, state: AdmittanceState, m: ForceInputs, period: float):
    """u, then the admittance's semi-implicit Euler step (force_law.KernelLaw.step)."""
    delta_f = m.f_e - m.f_d
    x_a_ddot = (-delta_f - g.damping * state.x_a_dot - g.stiffness * state.x_a) * state.scale / g.mass
    x_c_dot = m.x_dot + m.x_t_dot
    u = x_a_ddot - m.x_t_ddot + g.kd * (state.x_a_dot - x_c_dot) + g.kp * (state.x_a - m.x_c)
    x_a_dot = state.x_a_dot + period * x_a_ddot
    return u, m.f_e_dot - m.f_d_dot, delta_f, AdmittanceState(state.x_a + period * x_a_dot, x_a_dot, state.scale)


class AdmittanceLaw(KernelLaw):
    step, theta_of = staticmethod(step), staticmethod(no_model)

    def __init__(self, gains: AdmittanceGains):
        self.gains = gains
        self.reset()

    x_a = property(lambda self: self.state.x_a)
    x_a_dot = property(lambda self: self.state.x_a_dot)

    def configure(self, gains: AdmittanceGains):
        self.gains = gains

    def reset(self):
        self.state = AdmittanceState(0.0, 0.0, 1.0)
