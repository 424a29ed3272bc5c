"""What every force law reads and gives, and the sliding quantities of eq. 10-13.

All scalars are along the inward contact normal (the paper's 1-D force axis): x is the tool's
indentation, xt the tissue's motion towards the tool, xc = x + xt the tissue's compression, Fe
the contact force (> 0 pressing). A force law is a rule object:

    law.configure(gains)      new gains from the next update (the law's state is kept)
    law.reset()               back to the initial state
    law.update(inputs, period) -> ForceOutput
    law.theta_hat             (3,) its estimate in the paper's θ (eq. 9), or zeros without a model
    law.soften(factor)        multiply its loop gain by factor (the oscillation guard's step)

The laws are in kb_adaptive, elastic_adaptive, admittance, pi_force and identified; laws.py
chooses one by the controller's `law` parameter.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ForceInputs:
    """What the law reads each period (contact-normal scalars, SI)."""
    f_e: float  # N, filtered contact force
    f_e_dot: float  # N/s, its time derivative
    f_d: float  # N, desired force and its derivatives
    f_d_dot: float
    f_d_ddot: float
    x_dot: float  # m/s, tool velocity along the normal
    x_t_dot: float  # m/s, tissue velocity towards the tool
    x_t_ddot: float  # m/s²
    x_c: float = 0.0  # m, compression xc = x + xt (0 at first contact)


@dataclass(frozen=True)
class ForceOutput:
    u: float  # m/s², commanded acceleration along the normal (eq. 14)
    s: float  # N/s, sliding variable (eq. 12-13); ΔḞ for the laws without one (impedance, pi)
    delta_f: float  # N, ΔF = Fe − Fd
    theta_hat: np.ndarray  # θ̂ used for u (before this period's update)


@dataclass(frozen=True)
class Sliding:
    """Eq. 10-13 for one period."""
    delta_f: float  # N, ΔF = Fe − Fd (eq. 10)
    delta_f_dot: float  # N/s
    f_s_dot: float  # N/s, Ḟs = Ḟd − a·ΔF (eq. 11)
    f_s_ddot: float  # N/s², F̈s = F̈d − a·ΔḞ
    s: float  # N/s, s = Ḟe − Ḟs = ΔḞ + a·ΔF (eq. 12-13)


def sliding(m: ForceInputs, a) -> Sliding:
    delta_f = m.f_e - m.f_d
    delta_f_dot = m.f_e_dot - m.f_d_dot
    return Sliding(delta_f, delta_f_dot, m.f_d_dot - a * delta_f, m.f_d_ddot - a * delta_f_dot,
                   delta_f_dot + a * delta_f)


def eq14(m: ForceInputs, q: Sliding, theta_1, theta_2, theta_3, k):
    """u = −ẍt − θ̂3·ẋc + θ̂1·F̈s + θ̂2·Ḟs − k·s (eq. 14), ẋc = ẋ + ẋt; floats or (N,) arrays."""
    return -m.x_t_ddot - theta_3 * (m.x_dot + m.x_t_dot) + theta_1 * q.f_s_ddot + theta_2 * q.f_s_dot - k * q.s


class KernelLaw:
    """A force law whose arithmetic is its module's kernel, one function for one run or N
    (kb_common.runs: the batched engine stacks the runs' gains and states and calls it too):

        step(gains, state, inputs, period) -> (u, s, ΔF, the next state)
        theta_of(state) -> θ̂ of the state, (3,) (or (3, N))

    The state is a NamedTuple with a field `scale`, the loop gain's multiplier (soften)."""
    step = theta_of = None

    @property
    def theta_hat(self) -> np.ndarray:
        return self.theta_of(self.state)

    def soften(self, factor: float):
        self.state = self.state._replace(scale=self.state.scale * factor)

    def update(self, m: ForceInputs, period: float) -> ForceOutput:
        state = self.state
        theta = self.theta_of(state)
        u, s, delta_f, self.state = self.step(self.gains, state, m, period)
        return ForceOutput(u=u, s=s, delta_f=delta_f, theta_hat=theta)


def check_finite_nonnegative(names: str, *values):
    """ValueError naming `names` unless every value is finite and >= 0."""
    if not all(np.isfinite(v) and v >= 0 for v in values):
        raise ValueError(f"{names} must be finite and >= 0")
