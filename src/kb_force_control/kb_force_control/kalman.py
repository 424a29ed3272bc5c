"""Kalman filter of the measured contact force, estimating Fe, Ḟe and F̈e (filterpy).

Constant-acceleration model: state [F, Ḟ, F̈], driven by white jerk of spectral density q
(continuous white noise of spectral density q, N²/s⁵, so tuning
does not depend on the rate), measurement z = F + v, var(v) = r.
"""
from __future__ import annotations

import numpy as np
from filterpy.common import Q_continuous_white_noise
from filterpy.kalman import KalmanFilter


def make_force_filter(period: float, jerk_density: float, measurement_std: float) -> KalmanFilter:
    """A 3-state filter for one force axis, sampled every `period` s."""
    if not period > 0:
        raise ValueError(f"filter period must be > 0, got {period}")
    kf = KalmanFilter(dim_x=3, dim_z=1)
    dt = period
    kf.F = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    kf.H = np.array([[1.0, 0.0, 0.0]])
    tune_force_filter(kf, period, jerk_density, measurement_std)
    kf.P = np.diag([measurement_std**2 + 1e-12, 1.0, 100.0])
    return kf


def tune_force_filter(kf: KalmanFilter, period: float, jerk_density: float, measurement_std: float):
    """Set Q and R in place (live retuning keeps the state and covariance)."""
    if not (jerk_density > 0 and measurement_std > 0):
        raise ValueError("jerk_density and measurement_std must be > 0")
    kf.Q = Q_continuous_white_noise(dim=3, dt=period, spectral_density=jerk_density)
    kf.R = np.array([[measurement_std**2]])


def filter_step(kf: KalmanFilter, z: float) -> tuple[float, float]:
    """Predict to this sample, correct with measurement z; returns (F̂e, dF̂e/dt)."""
    kf.predict()
    kf.update(np.array([z]))
    return float(kf.x[0, 0]), float(kf.x[1, 0])
