"""The controller's own estimate of the tissue point's velocity and acceleration from the tracker.

A tracker that is not exact (kb_tissue_sim.tracker) reports a held, noisy, late position and no
derivatives; the motion compensation of eq. 14 needs ẋt and ẍt. Two modes
(adaptive_force_controller.tissue_filter_mode), both of a constant-acceleration model per axis
with a critically damped triple pole set by ω = 2π·bandwidth; bandwidth 0: the tracker's own
p, v, a pass through. Both start at the first position with zero velocity and acceleration.

continuous (TissueMotionFilter): a continuous observer fed the held position every period,

    e = p − p̂,   dp̂/dt = v̂ + 3ω·e,   dv̂/dt = â + 3ω²·e,   dâ/dt = ω³·e

discretised by forward Euler at the control period (poles at z = 1 − ω·dt: stable and without
ringing for ω·dt < 1; the controller's check keeps ω·dt <= 0.5). Its estimates lag: at the
heartbeat (1.2 Hz) with a 10 Hz bandwidth, â lags ẍt by about 3·atan(1.2/10) = 0.36 rad; fed a
30 Hz staircase, it also sees the hold's sawtooth and half a sample of delay.

sampled (SampledMotionFilter): it knows the position is a held sample. Every control period dt
it predicts with the model, p̂ += v̂·dt + ½·â·dt², v̂ += â·dt; only when a new sample p arrives it
corrects, with Ts the time since the previous sample and r = p − p̂ (the fading-memory α-β-γ
filter, Morrison; Brookner, Tracking and Kalman Filtering Made Easy, ch. 1):

    θ = exp(−ω·Ts),   p̂ += (1 − θ³)·r,   v̂ += 1.5·(1 − θ)²·(1 + θ)·r/Ts,   â += (1 − θ)³·r/Ts²

These gains put the three poles of the error's sample-to-sample map at z = θ (in (0, 1) for every
ω·Ts > 0: stable at every accepted bandwidth, deadbeat as ω·Ts grows). Chosen over a Kalman
filter because the tracker's noise and the motion's jerk are not known to the controller: one
bandwidth, as in the continuous mode, sets the gains, and the filter has no covariance to carry.
Type 3: a constant acceleration is tracked without error once the transient has died.
A new sample is recognised by its value: the tissue node publishes the held sample bit for bit
each period (CDR float64; the engine passes the tracker's array itself) and its stamp is the
period's, not the sample's (kb_tissue_sim.tissue_node), so "p differs from the previous p" is
the only mark there is. A new sample equal to the previous one to the last bit (a still tissue
seen without noise) counts as no sample: the filter keeps predicting and corrects at the next.
"""
from __future__ import annotations

import math

import numpy as np

MAX_OMEGA_DT = 0.5  # the largest ω·dt the controller accepts in the continuous mode
MODES = ("continuous", "sampled", "harmonic")  # harmonic: tissue_estimator.py


class TissueMotionFilter:
    def __init__(self, bandwidth: float, period: float):
        self.omega = 2 * math.pi * bandwidth  # rad/s
        self.period = period  # s
        self.passthrough = bandwidth == 0.0
        self._state = None  # p̂ (m), v̂ (m/s), â (m/s²), each (3,) (or (N, 3): the batch)

    def update(self, p: np.ndarray, v: np.ndarray, a: np.ndarray, captured: float, now: float) -> tuple:
        """(p̂, v̂, â) for this period from the tracker's report; the report itself at bandwidth 0.
        captured: the capture time of p, now: the period's, s (the harmonic estimator's; unused here)."""
        if self.passthrough:
            return p, v, a
        if self._state is None:
            self._state = (np.array(p, float), np.zeros(np.shape(p)), np.zeros(np.shape(p)))
            return self._state
        self._state = self._step(p)
        return self._state

    def _step(self, p: np.ndarray) -> tuple:
        return observer_step(self._state, p, self.omega, self.period)


class SampledMotionFilter(TissueMotionFilter):
    def __init__(self, bandwidth: float, period: float):
        super().__init__(bandwidth, period)
        self._last_p = None  # the newest sample, m (3,)
        self._periods = 0  # control periods since it arrived

    def update(self, p: np.ndarray, v: np.ndarray, a: np.ndarray, captured: float, now: float) -> tuple:
        if self._last_p is None:
            self._last_p = np.array(p, float)
        return super().update(p, v, a, captured, now)

    def _step(self, p: np.ndarray) -> tuple:
        state, self._last_p, self._periods = sampled_step(self._state, self._last_p, self._periods, p, self.omega,
                                                          self.period)
        return state


def sampled_step(state: tuple, last_p, periods, p, w, dt) -> tuple:
    """One control period of the sampled mode: predict, and correct where p is a new sample ->
    (state, the newest sample, periods since it); one run (p (3,)) or N rows (p (N, 3), periods,
    w and dt (N, 1))."""
    predicted = predict(state, dt)
    periods = periods + 1
    new = np.any(p != last_p, axis=-1, keepdims=True)
    if not new.any():
        return predicted, last_p, periods
    corrected = correct(predicted, p, w, periods * dt)
    return (tuple(np.where(new, c, x) for c, x in zip(corrected, predicted)), np.where(new, p, last_p),
            np.where(new, 0, periods))


def observer_step(state: tuple, p, w, dt) -> tuple:
    """One forward-Euler step of the observer: state (p̂, v̂, â) and p (m) of one run (3,) or of N
    runs (N, 3), with w (rad/s) and dt (s) broadcasting against them (the batched twin's)."""
    p_hat, v_hat, a_hat = state
    e = p - p_hat
    return (p_hat + dt * (v_hat + 3 * w * e), v_hat + dt * (a_hat + 3 * w * w * e), a_hat + dt * (w ** 3 * e))


def predict(state: tuple, dt) -> tuple:
    """The constant-acceleration model over dt (s): state (p̂, v̂, â) of one run or of N (broadcasting)."""
    p_hat, v_hat, a_hat = state
    return p_hat + v_hat * dt + 0.5 * a_hat * dt * dt, v_hat + a_hat * dt, a_hat


def correct(state: tuple, p, w, ts) -> tuple:
    """The fading-memory correction by the sample p (m), w (rad/s), ts (s) since the previous sample."""
    p_hat, v_hat, a_hat = state
    r = p - p_hat
    theta = np.exp(-w * ts)
    return (p_hat + (1 - theta ** 3) * r, v_hat + 1.5 * (1 - theta) ** 2 * (1 + theta) * r / ts,
            a_hat + (1 - theta) ** 3 * r / (ts * ts))
