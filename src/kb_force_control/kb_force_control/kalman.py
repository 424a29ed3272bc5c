"""Kalman filter of the measured contact force, estimating F, Ḟ and F̈ per axis (filterpy).

Constant-acceleration model per force axis: state [F, Ḟ, F̈], driven by continuous white jerk of
spectral density q (N²/s⁵; a rate-independent tuning), measurement z = F + v with var(v) = r.
The three axes are independent blocks of one filter (state of 9), one predict/update per period.
The model is time-invariant, so the gain K and covariance P converge; once an update leaves both
bit for bit unchanged (with the paper's settings, early in a run), the filter goes on with
filterpy's steady-state predict/update (the same state arithmetic without the P and K work, so
the same estimates to the last bit) until a coasted period or a retune moves P again. Settings
whose P keeps flipping a last bit stay on the full filter.
"""
from __future__ import annotations

import numpy as np
from filterpy.common import Q_continuous_white_noise
from filterpy.kalman import KalmanFilter

AXES = 3
ORDER = 3  # F, Ḟ, F̈


class SensorFault(Exception):
    """The sensor gave no valid reading for longer than the filter may extrapolate."""


class ForceFilter:
    """update(z (3,) or None) -> (F̂ (3,), dF̂/dt (3,)); retune(q, std) keeps the state.

    A rejected reading (None) is coasted over by prediction, at most `max_coast` periods in a row:
    a constant-acceleration prediction runs away quickly, so beyond that SensorFault is raised.
    """

    def __init__(self, period: float, jerk_density: float, measurement_std: float, max_coast: int = 5):
        if not period > 0:
            raise ValueError(f"filter period must be > 0, got {period}")
        self.period = period
        self.max_coast = max_coast
        self.coasting = 0  # rejected readings in a row
        self.coasted = 0  # in all
        kf = KalmanFilter(dim_x=AXES * ORDER, dim_z=AXES)
        block = np.array([[1.0, period, period * period / 2], [0.0, 1.0, period], [0.0, 0.0, 1.0]])
        kf.F = np.kron(np.eye(AXES), block)
        kf.H = np.kron(np.eye(AXES), np.array([[1.0, 0.0, 0.0]]))
        self.kf = kf
        self.steady = False  # K and P have converged: steady-state predict/update
        self.retune(jerk_density, measurement_std)
        kf.P = np.kron(np.eye(AXES), np.diag([measurement_std**2, 1.0, 100.0]))

    def retune(self, jerk_density: float, measurement_std: float):
        if not (jerk_density > 0 and measurement_std > 0):
            raise ValueError("jerk_density and measurement_std must be > 0")
        q = Q_continuous_white_noise(dim=ORDER, dt=self.period, spectral_density=jerk_density)
        self.kf.Q = np.kron(np.eye(AXES), q)
        self.kf.R = np.eye(AXES) * measurement_std**2
        self.steady = False

    def update(self, z: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Predict to this sample and correct with the measured force z (N, 3 axes); z None (a
        rejected measurement): predict only, the filter coasts."""
        if z is None:
            self.coasting += 1
            self.coasted += 1
            if self.coasting > self.max_coast:
                raise SensorFault(f"no valid force reading for {self.coasting} periods in a row; the filter "
                                  "stops rather than extrapolate")
            self.steady = False  # P grows while coasting
            self.kf.predict()
        else:
            self.coasting = 0
            self._correct(np.asarray(z, float))
        x = self.kf.x.reshape(AXES, ORDER)
        return x[:, 0].copy(), x[:, 1].copy()

    def _correct(self, z: np.ndarray):
        """Predict and update with z: filterpy's full filter until K and P stop changing."""
        kf = self.kf
        if self.steady:
            kf.predict_steadystate()
            kf.update_steadystate(z)
            return
        K, P = kf.K.copy(), kf.P.copy()
        kf.predict()
        kf.update(z)
        self.steady = np.array_equal(K, kf.K) and np.array_equal(P, kf.P)
