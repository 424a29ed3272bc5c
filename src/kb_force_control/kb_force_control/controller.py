"""The adaptive Kelvin-Boltzmann force-tracking law (eq. 10-17) as a plain rule object.

All scalars are along the inward contact normal (the paper's 1-D force axis): x is the tool's
indentation, xt the tissue's motion towards the tool, Fe the contact force (> 0 pressing).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

REGRESSORS = ("reference", "sliding")


@dataclass(frozen=True)
class ForceGains:
    k: float  # s (gain on s = ΔḞ + a·ΔF, in u = ... − k·s, u in m/s²)
    a: float  # 1/s
    L: tuple  # adaptation gains L1, L2, L3 (eq. 15-17); all 0: fixed-parameter controller
    regressor: str = "reference"  # "sliding": F̈s, Ḟs as printed; "reference": F̈d, Ḟd
    theta_min: tuple = (-math.inf, -math.inf, -math.inf)  # projection box of θ̂
    theta_max: tuple = (math.inf, math.inf, math.inf)

    def __post_init__(self):
        values = (self.k, self.a, *self.L)
        if len(self.L) != 3 or not all(math.isfinite(v) and v >= 0 for v in values):
            raise ValueError("k, a and L1..L3 must be finite and >= 0")
        if self.regressor not in REGRESSORS:
            raise ValueError(f"regressor must be one of {REGRESSORS}, got {self.regressor!r}")
        if not all(lo < hi for lo, hi in zip(self.theta_min, self.theta_max)):
            raise ValueError("theta_min must be below theta_max")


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


@dataclass(frozen=True)
class ForceOutput:
    u: float  # m/s², commanded acceleration along the normal (eq. 14)
    s: float  # N/s, sliding variable (eq. 12-13)
    delta_f: float  # N, ΔF = Fe − Fd
    theta_hat: np.ndarray  # θ̂ used for u (before this period's update)


class AdaptiveForceLaw:
    """configure(gains), reset(theta_hat_0), update(inputs, period) -> ForceOutput."""

    def __init__(self, gains: ForceGains, theta_hat_0):
        self.theta_hat = np.zeros(3)
        self.configure(gains)
        self.reset(theta_hat_0)

    def configure(self, gains: ForceGains):
        """New gains take effect at the next update; θ̂ is kept."""
        self.gains = gains
        self._box = np.array(gains.theta_min, float), np.array(gains.theta_max, float)
        self.theta_hat = self._project(self.theta_hat)

    def reset(self, theta_hat_0):
        theta = np.asarray(theta_hat_0, float)
        if theta.shape != (3,) or not np.all(np.isfinite(theta)):
            raise ValueError(f"theta_hat_0 must be 3 finite numbers, got {theta_hat_0}")
        self.theta_hat = self._project(theta)

    def update(self, m: ForceInputs, period: float) -> ForceOutput:
        g = self.gains
        delta_f = m.f_e - m.f_d  # eq. 10
        delta_f_dot = m.f_e_dot - m.f_d_dot
        f_s_dot = m.f_d_dot - g.a * delta_f  # eq. 11
        f_s_ddot = m.f_d_ddot - g.a * delta_f_dot
        s = delta_f_dot + g.a * delta_f  # eq. 12-13
        x_c_dot = m.x_dot + m.x_t_dot
        th1, th2, th3 = self.theta_hat
        u = -m.x_t_ddot - th3 * x_c_dot + th1 * f_s_ddot + th2 * f_s_dot - g.k * s  # eq. 14
        out = ForceOutput(u=u, s=s, delta_f=delta_f, theta_hat=self.theta_hat.copy())
        if g.regressor == "reference":  # desired-compensation variant of eq. 15-16
            r1, r2 = m.f_d_ddot, m.f_d_dot
        else:
            r1, r2 = f_s_ddot, f_s_dot
        theta_hat_dot = np.array([-g.L[0] * s * r1, -g.L[1] * s * r2, g.L[2] * s * x_c_dot])  # eq. 15-17
        self.theta_hat = self._project(self.theta_hat + period * theta_hat_dot)
        return out

    def _project(self, theta: np.ndarray) -> np.ndarray:
        lo, hi = self._box
        return np.minimum(np.maximum(theta, lo), hi)  # np.clip, at a third of its cost
