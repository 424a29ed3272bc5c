"""A tissue-motion estimator behind a slow, late, noisy tracker: a bank of harmonic oscillators.

The tissue point moves with respiration and heartbeat, each quasi-periodic. Per axis, the
position is modelled as an offset plus two Fourier series whose phases advance at frequencies
that are themselves states (a dual Fourier series with online frequencies: Richa, Bó, Poignet,
ICRA 2010; an extended Kalman filter through the imaging delay: Yuen et al., IJRR 2009):

    xt(t) = c + Σ_{k=1..Kr} (a_rk·cos kφr + b_rk·sin kφr) + Σ_{k=1..Kh} (a_hk·cos kφh + b_hk·sin kφh)
    φ̇r = ωr,  φ̇h = ωh,  ω̇r, ω̇h, ċ, ȧ, ḃ: white noise (random walks; ω's relative to its first guess)

State per axis x = (φr, ωr, φh, ωh, c, a_r1, b_r1, ..., a_h1, b_h1, ...). Each tracker sample
z (m) taken at its capture time tc is fused there: the state is propagated from the time of the
previous fusion to tc (φ += ω·dt, covariance F·P·Fᵀ + Q·dt), then corrected by the EKF update
with H = ∂xt/∂x at tc and R = σ². Every control period the output is the model's value at now,
from the last fused state, with the analytic derivatives (the phases advanced by ω̂·(t − tc)):

    x̂t = xt(φ + ω·τ),   ẋt = Σ k·ω·(−a·sin kφ + b·cos kφ),   ẍt = −Σ (k·ω)²·(a·cos kφ + b·sin kφ)

(the sums over both oscillators, τ = t − tc). The offset's own rate is taken as zero. Samples
older than the last fused one (out of order) are dropped. Nothing of the estimator's state enters
the force law's identification in a circle: it reads the tracker only, never the force.

Every function below works on a state of any leading shape (3,) axes of one run, or (N, 3) of N
runs: arrays (..., n) and covariances (..., n, n).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kb_common.spec import Param

OSCILLATORS = ("respiration", "heart")
PHASE, OMEGA = (0, 2), (1, 3)  # state index of each oscillator's phase and angular frequency
OFFSET = 4  # state index of c
BAND = 2.0  # each frequency stays within [1/BAND, BAND] times its first guess


@dataclass(frozen=True)
class EstimatorSettings:
    frequencies: tuple  # initial guess of (respiration, heart) frequency, Hz
    harmonics: tuple  # (Kr, Kh)
    noise: float  # the tracker's noise, standard deviation, m (R = noise²)
    frequency_drift: float  # random walk of each ω, relative to its first guess, per √s
    shape_drift: float  # random walk of each Fourier coefficient, m per √s
    frequency_spread: float = 0.05  # initial standard deviation of each frequency, relative (wider: a
    # local optimum of the fit at the start, measured on 1 of 4 noise seeds at 0.2)
    amplitude: float = 5e-3  # initial standard deviation of each coefficient, m

    @property
    def size(self) -> int:
        return OFFSET + 1 + 2 * sum(self.harmonics)

    def coefficient_slices(self) -> tuple:
        kr, kh = self.harmonics
        return slice(OFFSET + 1, OFFSET + 1 + 2 * kr), slice(OFFSET + 1 + 2 * kr, OFFSET + 1 + 2 * (kr + kh))


def initial(settings: EstimatorSettings, position) -> tuple:
    """The state and covariance at the first sample: offset = that sample, no oscillation yet."""
    position = np.asarray(position, float)
    x = np.zeros(position.shape + (settings.size,))
    P = np.zeros(position.shape + (settings.size, settings.size))
    idx = np.arange(settings.size)
    for i, f in enumerate(settings.frequencies):
        x[..., OMEGA[i]] = 2 * math.pi * f
        P[..., OMEGA[i], OMEGA[i]] = (2 * math.pi * f * settings.frequency_spread) ** 2
    x[..., OFFSET] = position
    P[..., OFFSET, OFFSET] = settings.noise ** 2
    coef = idx[OFFSET + 1:]
    P[..., coef, coef] = settings.amplitude ** 2
    return x, P


def evaluate(settings: EstimatorSettings, x, tau=0.0) -> tuple:
    """(x̂t, ẋt, ẍt) of state x, tau s after its time (each of x's leading shape), and ∂x̂t/∂x at tau."""
    p = np.array(x[..., OFFSET])
    v, a = np.zeros_like(p), np.zeros_like(p)
    H = np.zeros_like(x)
    H[..., OFFSET] = 1.0
    for i, coef in enumerate(settings.coefficient_slices()):
        K = settings.harmonics[i]
        k = np.arange(1, K + 1)
        w = x[..., OMEGA[i], None]
        phi = k * (x[..., PHASE[i], None] + w * np.asarray(tau)[..., None])
        cos, sin = np.cos(phi), np.sin(phi)
        ca, cb = x[..., coef][..., 0::2], x[..., coef][..., 1::2]
        p = p + (ca * cos + cb * sin).sum(-1)
        slope = k * (cb * cos - ca * sin)  # ∂/∂φ of each harmonic
        v = v + (w * slope).sum(-1)
        a = a - (k * k * w * w * (ca * cos + cb * sin)).sum(-1)
        H[..., PHASE[i]] = slope.sum(-1)
        H[..., OMEGA[i]] = (slope * np.asarray(tau)[..., None]).sum(-1)
        H[..., coef.start:coef.stop:2], H[..., coef.start + 1:coef.stop:2] = cos, sin
    return p, v, a, H


def propagate(settings: EstimatorSettings, x, P, dt) -> tuple:
    """The state and covariance dt s later (dt of x's leading shape, or a float): φ += ω·dt."""
    dt = np.asarray(dt, float)
    x = np.array(x)
    P = np.array(P)
    for i in range(len(OSCILLATORS)):
        x[..., PHASE[i]] += x[..., OMEGA[i]] * dt
        d = dt[..., None] if dt.ndim else dt
        P[..., PHASE[i], :] += d * P[..., OMEGA[i], :]
        P[..., :, PHASE[i]] += d * P[..., :, OMEGA[i]]
    q_c = settings.shape_drift ** 2 * dt
    for i, f in enumerate(settings.frequencies):
        P[..., OMEGA[i], OMEGA[i]] += (2 * math.pi * f * settings.frequency_drift) ** 2 * dt
    for j in range(OFFSET, settings.size):
        P[..., j, j] += q_c
    return x, P


def fuse(settings: EstimatorSettings, x, P, z) -> tuple:
    """The EKF correction by the sample z (m) taken at the state's time (z of x's leading shape)."""
    p, _, _, H = evaluate(settings, x)
    PH = np.einsum("...ij,...j->...i", P, H)
    S = np.einsum("...i,...i->...", H, PH) + settings.noise ** 2
    gain = PH / S[..., None]
    x = x + gain * (np.asarray(z) - p)[..., None]
    for i, f in enumerate(settings.frequencies):  # each frequency kept in its band: no swap, no alias
        x[..., OMEGA[i]] = np.clip(x[..., OMEGA[i]], 2 * math.pi * f / BAND, 2 * math.pi * f * BAND)
    P = P - gain[..., :, None] * PH[..., None, :]
    return x, 0.5 * (P + np.swapaxes(P, -1, -2))


ESTIMATOR_PARAMS = (
    Param("estimator_frequencies", [0.25, 1.2], "the harmonic estimator's first guess of the respiration and heart "
          "frequencies, Hz (refined online)", 0.01, 10.0, read_only=True),
    Param("estimator_respiration_harmonics", 2, "the harmonic estimator's Fourier terms of respiration", 1, 10,
          read_only=True),
    Param("estimator_heart_harmonics", 4, "the harmonic estimator's Fourier terms of the heartbeat", 1, 10,
          read_only=True),
    Param("estimator_noise", 1.0e-4, "the tracker's noise the harmonic estimator assumes, standard deviation, m",
          1e-7, 0.01, read_only=True),
    Param("estimator_frequency_drift", 0.003, "the harmonic estimator's random walk of each frequency, relative "
          "to its first guess, per √s", 0.0, 10.0, read_only=True),
    Param("estimator_latency", 0.0, "lock-step nodes only, where the tracker is stamped with the period: the "
          "tracker's latency, s; a new sample (a new value) is taken as captured this long before the period it "
          "arrives in", 0.0, 1.0, read_only=True),
    Param("estimator_shape_drift", 3.0e-6, "the harmonic estimator's random walk of each Fourier coefficient, "
          "m per √s", 0.0, 0.01, read_only=True),
)


def estimator_settings(v: dict) -> EstimatorSettings:
    """The settings of the controller's parameters v."""
    if len(v["estimator_frequencies"]) != 2:
        raise ValueError("estimator_frequencies must be [respiration, heart] in Hz")
    return EstimatorSettings(tuple(v["estimator_frequencies"]), (v["estimator_respiration_harmonics"],
                             v["estimator_heart_harmonics"]), v["estimator_noise"], v["estimator_frequency_drift"],
                             v["estimator_shape_drift"])


class HeldSampleClock:
    """The capture time of a held tracker report stamped with its period (the lock-step nodes): a
    report whose value differs from the previous one is a new sample, captured `latency` s before
    now; otherwise the previous capture time holds. A new sample equal to the previous one to the
    last bit (a still tissue seen without noise) counts as none, as in the sampled mode."""

    def __init__(self, latency: float):
        self.latency = latency
        self._last = None  # (the report, its capture time)

    def captured(self, p, now: float) -> float:
        if self._last is None:
            self._last = (np.array(p, float), now)  # the first report: the registration at first contact
        elif not np.array_equal(p, self._last[0]):
            self._last = (np.array(p, float), now - self.latency)
        return self._last[1]


class HarmonicMotionEstimator:
    """update(p, v, a, captured, now) -> (x̂t, ẋt, ẍt) at now, one run (3 axes).

    p: the tracker's newest sample (m, (3,)), captured: its capture time, now: the period's (s);
    v, a: the tracker's derivatives, unused (a camera has none). A sample whose capture time is
    newer than the last fused one is fused at its capture time. bandwidth 0: the tracker's report
    passes through (the exact tracker), as in the other modes."""

    def __init__(self, settings: EstimatorSettings, bandwidth: float):
        self.settings = settings
        self.passthrough = bandwidth == 0.0
        self._x = self._P = None
        self._fused_at = None  # s, the capture time of the last fused sample

    def update(self, p, v, a, captured: float, now: float) -> tuple:
        if self.passthrough:
            return p, v, a
        if self._x is None:
            self._x, self._P = initial(self.settings, p)
            self._fused_at = captured
        elif captured > self._fused_at:
            self._x, self._P = propagate(self.settings, self._x, self._P, captured - self._fused_at)
            self._x, self._P = fuse(self.settings, self._x, self._P, p)
            self._fused_at = captured
        p_hat, v_hat, a_hat, _ = evaluate(self.settings, self._x, now - self._fused_at)
        return p_hat, v_hat, a_hat
