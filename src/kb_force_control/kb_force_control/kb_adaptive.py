"""The paper's law (eq. 10-17): laws kb_adaptive, kb_fixed (L = 0) and kb_true (L = 0, θ̂ = θ).

    ΔF = Fe − Fd,  Ḟs = Ḟd − a·ΔF,  F̈s = F̈d − a·ΔḞ,  s = ΔḞ + a·ΔF           (eq. 10-13)
    u  = −ẍt − θ̂3·ẋc + θ̂1·F̈s + θ̂2·Ḟs − k·s                                  (eq. 14)
    dθ̂1/dt = −L1·s·r1,  dθ̂2/dt = −L2·s·r2,  dθ̂3/dt = L3·s·ẋc                (eq. 15-17)

with (r1, r2) = (F̈s, Ḟs) as printed (regressor 'sliding') or (F̈d, Ḟd) (regressor 'reference',
the desired-compensation variant, docs/DEPARTURES.md). θ̂ is kept in a box by projection: for a
box and diagonal gains, the projection of the gradient law onto the box is the Euler step
clipped to it (docs/CONTROL.md gives why it keeps the Lyapunov argument). 'box' uses
[theta_min, theta_max] as given; 'physical' raises the lower bounds to theta_floor > 0, so that
θ̂1 = α/β, θ̂2 = 1/β, θ̂3 = γ/β stay positive, as the tissue's are.
"""
from __future__ import annotations

from dataclasses import dataclass
from operator import attrgetter
from functools import cached_property
from typing import NamedTuple

import numpy as np

from kb_force_control.force_law import ForceInputs, KernelLaw, check_finite_nonnegative, eq14, sliding

REGRESSORS = ("reference", "sliding")
PROJECTIONS = ("box", "physical")


@dataclass(frozen=True)
class ForceGains:
    k: float  # s (gain on s = ΔḞ + a·ΔF, in u = ... − k·s, u in m/s²)
    a: float  # 1/s
    L: tuple  # adaptation gains L1, L2, L3 (eq. 15-17); all 0: fixed-parameter controller
    regressor: str = "reference"  # "sliding": F̈s, Ḟs as printed; "reference": F̈d, Ḟd
    theta_min: tuple = (-np.inf, -np.inf, -np.inf)  # projection box of θ̂
    theta_max: tuple = (np.inf, np.inf, np.inf)
    projection: str = "box"
    theta_floor: tuple = (1e-4, 1e-3, 1e-2)  # 'physical': positive lower bounds of θ̂

    def __post_init__(self):
        if len(self.L) != 3:
            raise ValueError("L must have 3 values (L1, L2, L3)")
        check_finite_nonnegative("k, a and L1..L3", self.k, self.a, *self.L)
        if self.regressor not in REGRESSORS:
            raise ValueError(f"regressor must be one of {REGRESSORS}, got {self.regressor!r}")
        if self.projection not in PROJECTIONS:
            raise ValueError(f"projection must be one of {PROJECTIONS}, got {self.projection!r}")
        if not all(f > 0 for f in self.theta_floor):
            raise ValueError("theta_floor must be > 0")
        lo, hi = self.box
        if not np.all(lo < hi):
            raise ValueError("theta_min (raised to theta_floor by the physical projection) must be below theta_max")

    @cached_property
    def box(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.array(self.theta_min, float)
        if self.projection == "physical":
            lo = np.maximum(lo, self.theta_floor)
        return lo, np.array(self.theta_max, float)


class AdaptiveState(NamedTuple):
    theta_hat: np.ndarray  # (3,): θ̂1, θ̂2, θ̂3
    scale: float  # the multiplier of k (soften)


def step(g: ForceGains, state: AdaptiveState, m: ForceInputs, period: float):
    """Eq. 10-17 for one period (force_law.KernelLaw.step): u from θ̂, then θ̂'s Euler step
    clipped to the box."""
    q = sliding(m, g.a)
    theta = state.theta_hat
    th1, th2, th3 = theta
    u = eq14(m, q, th1, th2, th3, g.k * state.scale)
    if g.regressor == "reference":  # desired-compensation variant of eq. 15-16
        r1, r2 = m.f_d_ddot, m.f_d_dot
    else:
        r1, r2 = q.f_s_ddot, q.f_s_dot
    s, (L1, L2, L3) = q.s, g.L
    theta_hat_dot = np.array((-L1 * s * r1, -L2 * s * r2, L3 * s * (m.x_dot + m.x_t_dot)))  # eq. 15-17
    lo, hi = g.box
    return u, s, q.delta_f, AdaptiveState(np.minimum(np.maximum(theta + period * theta_hat_dot, lo), hi), state.scale)


def project(theta: np.ndarray, lo, hi) -> np.ndarray:
    return np.minimum(np.maximum(theta, lo), hi)  # np.clip, at a third of its cost


class AdaptiveForceLaw(KernelLaw):
    """configure(gains), reset(), update(inputs, period) -> ForceOutput; θ̂ starts at theta_hat_0."""
    step, theta_of = staticmethod(step), staticmethod(attrgetter("theta_hat"))

    def __init__(self, gains: ForceGains, theta_hat_0):
        theta = np.asarray(theta_hat_0, float)
        if theta.shape != (3,) or not np.all(np.isfinite(theta)):
            raise ValueError(f"theta_hat_0 must be 3 finite numbers, got {theta_hat_0}")
        self.theta_hat_0 = theta
        self.state = AdaptiveState(theta.copy(), 1.0)
        self.configure(gains)
        self.reset()

    def configure(self, gains: ForceGains):
        """New gains take effect at the next update; θ̂ is kept (projected into the new box)."""
        self.gains = gains
        self.state = self.state._replace(theta_hat=project(self.state.theta_hat, *gains.box))

    def reset(self):
        self.state = AdaptiveState(project(self.theta_hat_0, *self.gains.box), 1.0)


def true_theta(alpha: float, beta: float, gamma: float) -> tuple[float, float, float]:
    """The paper's θ of a Kelvin-Boltzmann tissue (eq. 9): θ1 = α/β, θ2 = 1/β, θ3 = γ/β."""
    return alpha / beta, 1.0 / beta, gamma / beta
