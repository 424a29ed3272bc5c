"""Kalman filter of the measured contact force, estimating F, Ḟ and F̈ per axis (filterpy).

Constant-acceleration model per force axis: state [F, Ḟ, F̈], driven by continuous white jerk of
spectral density q (N²/s⁵; a rate-independent tuning), measurement z = F + v with var(v) = r.
The three axes are independent blocks of one filter (state of 9), one predict/update per period.
The model is time-invariant, so the gain K and covariance P converge; once an update leaves both
bit for bit unchanged (with the paper's settings, early in a run), the filter goes on with
filterpy's steady-state predict/update (the same state arithmetic without the P and K work, so
the same estimates to the last bit) until a coasted period or a retune moves P again. Settings
whose P keeps flipping a last bit stay on the full filter.

A reading enters the state only if it is finite and within the sensor's range on every axis
(`accepted`, the one check of the single and the batched filter): beyond it, the filter coasts as
over a rejected reading. The arithmetic runs under numpy errstate (no warning reaches the
terminal); a state that is not finite afterwards is a SensorFault, and `faulted` says so.
"""
from __future__ import annotations

import numpy as np
from filterpy.common import Q_continuous_white_noise
from filterpy.kalman import KalmanFilter

AXES = 3
ORDER = 3  # F, Ḟ, F̈
SENSOR_RANGE = 100.0  # N per axis: the default measuring range of the force sensor (force_filter.sensor_range)


NOT_FINITE = "the filter's state is not finite; the filter stops"


class SensorFault(Exception):
    """The sensor gave no valid reading for longer than the filter may extrapolate."""


def coasted_too_long(coasting: int) -> str:
    return f"no valid force reading for {coasting} periods in a row; the filter stops rather than extrapolate"


def accepted(z: np.ndarray, sensor_range: float) -> np.ndarray:
    """Whether a reading z (3,) or each of N readings (N, 3) may enter the filter: finite and
    within ±sensor_range N on every axis (sensor_range: a float, or (N, 1) for N readings)."""
    with np.errstate(invalid="ignore"):
        return np.all(np.abs(z) <= sensor_range, axis=-1)  # NaN compares False


class ForceFilter:
    """update(z (3,) or None) -> (F̂ (3,), dF̂/dt (3,)); retune(q, std) keeps the state.

    A rejected reading (None, or not `accepted`) is coasted over by prediction, at most `max_coast`
    periods in a row: a constant-acceleration prediction runs away quickly, so beyond that
    SensorFault is raised.
    """

    def __init__(self, period: float, jerk_density: float, measurement_std: float, max_coast: int = 5,
                 sensor_range: float = SENSOR_RANGE):
        if not period > 0:
            raise ValueError(f"filter period must be > 0, got {period}")
        self.period = period
        self.max_coast = max_coast
        self.sensor_range = sensor_range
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
        rejected measurement, or one beyond the sensor's range): predict only, the filter coasts."""
        if z is not None and not accepted(np.asarray(z, float), self.sensor_range):
            z = None
        with np.errstate(all="ignore"):
            self._step(z)
        if not self.faulted:
            x = self.kf.x.reshape(AXES, ORDER)
            return x[:, 0].copy(), x[:, 1].copy()
        raise SensorFault(NOT_FINITE)

    @property
    def faulted(self) -> bool:
        """The state or its covariance holds a value that is not finite."""
        return not (np.isfinite(self.kf.x).all() and np.isfinite(self.kf.P).all())

    def _step(self, z: np.ndarray | None):
        if z is None:
            self.coasting += 1
            self.coasted += 1
            if self.coasting > self.max_coast:
                raise SensorFault(coasted_too_long(self.coasting))
            self.steady = False  # P grows while coasting
            self.kf.predict()
        else:
            self.coasting = 0
            self._correct(np.asarray(z, float))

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
