"""The controller's own estimate of the tissue point's velocity and acceleration from the tracker.

A tracker that is not exact (kb_tissue_sim.tracker) reports a held, noisy, late position and no
derivatives; the motion compensation of eq. 14 needs ẋt and ẍt. Per axis, a third-order observer
of a constant-acceleration model with its three poles at −ω (ω = 2π·bandwidth):

    e = p − p̂,   dp̂/dt = v̂ + 3ω·e,   dv̂/dt = â + 3ω²·e,   dâ/dt = ω³·e

discretised by forward Euler at the control period (poles at z = 1 − ω·dt: stable and without
ringing for ω·dt < 1; the controller's check keeps ω·dt <= 0.5). Its estimates lag: at the
heartbeat (1.2 Hz) with a 10 Hz bandwidth, â lags ẍt by about 3·atan(1.2/10) = 0.36 rad. It starts at the first
position with zero velocity and acceleration. Bandwidth 0: the tracker's own p, v, a pass through.
"""
from __future__ import annotations

import math

import numpy as np

MAX_OMEGA_DT = 0.5  # the largest ω·dt the controller accepts


class TissueMotionFilter:
    def __init__(self, bandwidth: float, period: float):
        self.omega = 2 * math.pi * bandwidth  # rad/s
        self.period = period  # s
        self._state = None  # p̂ (m), v̂ (m/s), â (m/s²), each (3,)

    def update(self, p: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple:
        """(p̂, v̂, â) for this period from the tracker's report; the report itself at bandwidth 0."""
        if self.omega == 0.0:
            return p, v, a
        if self._state is None:
            self._state = (np.array(p, float), np.zeros(3), np.zeros(3))
            return self._state
        self._state = observer_step(self._state, p, self.omega, self.period)
        return self._state


def observer_step(state: tuple, p, w, dt) -> tuple:
    """One forward-Euler step of the observer: state (p̂, v̂, â) and p (m) of one run (3,) or of N
    runs (N, 3), with w (rad/s) and dt (s) broadcasting against them (the batched twin's)."""
    p_hat, v_hat, a_hat = state
    e = p - p_hat
    return (p_hat + dt * (v_hat + 3 * w * e), v_hat + dt * (a_hat + 3 * w * w * e), a_hat + dt * (w ** 3 * e))
