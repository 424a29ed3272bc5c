"""The harmonic tissue-motion estimator (tissue_estimator.py) against analytic motions sampled by a
late, noisy 30 Hz tracker: each sample fused at its capture time, the state propagated to now."""
import math

import numpy as np
import pytest

from kb_common.spec import resolve
from kb_force_control.config import CONTROLLER_PARAMS, check_controller, make_tissue_filter
from kb_force_control.tissue_estimator import (EstimatorSettings, HarmonicMotionEstimator, HeldSampleClock,
                                               evaluate, fuse, initial, propagate)

pytestmark = pytest.mark.unit

DT, RATE, DELAY, NOISE = 1e-3, 30.0, 0.04, 1e-4  # s; Hz; s; m


def late_noisy_run(motion, seconds, settings, seed=1):
    """Errors (position m, velocity m/s, acceleration m/s²) of axis 0 per period after half the
    run: each sample taken every 1/RATE s, with NOISE, delivered DELAY s later and held."""
    est = HarmonicMotionEstimator(settings, 10.0)
    rng = np.random.default_rng(seed)
    in_transit, held, captured, errors = [], np.zeros(3), 0.0, []
    periods_per_sample = round(1 / (RATE * DT) * 1000) / 1000
    for i in range(round(seconds / DT)):
        t = i * DT
        if i % periods_per_sample < 1 and i:
            in_transit.append((t + DELAY, t, motion(t)[0] + rng.normal(0.0, NOISE, 3)))
        while in_transit and in_transit[0][0] <= t + 1e-12:
            _, captured, held = in_transit.pop(0)
        p, v, a = est.update(held, np.zeros(3), np.zeros(3), captured, t)
        if t >= seconds / 2:
            truth = motion(t)
            errors.append((p[0] - truth[0][0], v[0] - truth[1][0], a[0] - truth[2][0]))
    return np.sqrt(np.mean(np.square(errors), axis=0))


def sinusoids(terms):
    """Sum of A·sin(2π·f·t + φ) − its value at 0, for each (A m, f Hz, φ rad), on the 3 axes alike."""
    def motion(t):
        out = np.zeros((3, 3))
        for amp, f, phi in terms:
            w = 2 * math.pi * f
            out[0] += amp * (math.sin(w * t + phi) - math.sin(phi))
            out[1] += amp * w * math.cos(w * t + phi)
            out[2] -= amp * w * w * math.sin(w * t + phi)
        return [np.full(3, x) for x in out]
    return motion


SETTINGS = EstimatorSettings((0.25, 1.2), (2, 4), NOISE, 0.003, 3e-6)


def test_a_heartbeat_behind_a_late_noisy_camera_is_recovered_to_a_tenth_of_a_millimetre():
    """Respiration 3 mm at 0.25 Hz, heartbeat 2 mm at 1.2 Hz with 0.8 and 0.4 mm harmonics (the
    paper scenario's Z), 30 Hz, 40 ms late, 0.1 mm noise: over the second 10 s of 20 s the position
    error is under 0.1 mm RMS (the newest sample alone is off by the noise plus 40-73 ms of motion,
    about 2 mm), the velocity under 1 mm/s, the acceleration under 0.03 m/s²."""
    motion = sinusoids(((3e-3, 0.25, 0.5), (2e-3, 1.2, 0.3), (0.8e-3, 2.4, 0.6), (0.4e-3, 3.6, 0.9)))
    p, v, a = late_noisy_run(motion, 20.0, SETTINGS)
    assert p < 1e-4 and v < 1e-3 and a < 0.02, (p, v, a)


def test_a_pure_sinusoid_off_the_first_guess_is_found():
    """A 1 mm sinusoid at 1.3 Hz (78 bpm) with the heart guessed at 1.2 Hz, no respiration: the
    frequency state converges and the position error falls under 0.03 mm RMS."""
    motion = sinusoids(((1e-3, 1.3, 0.0),))
    p, v, _ = late_noisy_run(motion, 20.0, SETTINGS)
    assert p < 3e-5 and v < 5e-4, (p, v)


def test_the_kernel_takes_the_runs_on_a_leading_axis():
    """One state per run and axis, (N, 3, n): propagate, fuse and evaluate give, run by run, the
    values of the same calls on each run's own (3, n) state."""
    rng = np.random.default_rng(3)
    x, P = initial(SETTINGS, rng.normal(0, 1e-3, (4, 3)))
    x[..., 5:] = rng.normal(0, 1e-3, x[..., 5:].shape)
    dt, z, tau = rng.uniform(0.01, 0.05, (4, 3)), rng.normal(0, 1e-3, (4, 3)), rng.uniform(0, 0.1, (4, 3))
    xb, Pb = fuse(SETTINGS, *propagate(SETTINGS, x, P, dt), z)
    out = evaluate(SETTINGS, xb, tau)
    for r in range(4):
        xs, Ps = fuse(SETTINGS, *propagate(SETTINGS, x[r], P[r], dt[r]), z[r])
        assert np.allclose(xb[r], xs, rtol=1e-12, atol=0) and np.allclose(Pb[r], Ps, rtol=1e-12, atol=1e-30)
        for got, want in zip(out, evaluate(SETTINGS, xs, tau[r])):
            assert np.allclose(got[r], want, rtol=1e-12, atol=1e-30)


def test_the_derivatives_are_those_of_the_position():
    rng = np.random.default_rng(4)
    x, _ = initial(SETTINGS, np.zeros(3))
    x[..., 5:] = rng.normal(0, 1e-3, x[..., 5:].shape)
    h = 1e-5
    p0, v0, a0, _ = evaluate(SETTINGS, x, 0.3)
    pp, vp, _, _ = evaluate(SETTINGS, x, 0.3 + h)
    pm, vm, _, _ = evaluate(SETTINGS, x, 0.3 - h)
    assert np.allclose((pp - pm) / (2 * h), v0, rtol=1e-6) and np.allclose((vp - vm) / (2 * h), a0, rtol=1e-5)


def test_a_sample_not_newer_than_the_last_fused_is_not_fused_again():
    est = HarmonicMotionEstimator(SETTINGS, 10.0)
    est.update(np.zeros(3), None, None, 0.0, 0.0)
    first = est.update(np.full(3, 1e-3), None, None, 0.033, 0.05)
    again = est.update(np.full(3, 2e-3), None, None, 0.033, 0.05)  # the same capture time: a copy
    assert all(np.array_equal(a, b) for a, b in zip(first, again))
    older = est.update(np.full(3, 5e-3), None, None, 0.01, 0.05)  # out of order: dropped
    assert all(np.array_equal(a, b) for a, b in zip(first, older))


def test_the_mode_is_a_parameter_and_bandwidth_0_passes_the_exact_report_through():
    v = resolve(CONTROLLER_PARAMS, {"tissue_filter_mode": "harmonic"})
    f = make_tissue_filter(v)
    assert isinstance(f, HarmonicMotionEstimator)
    assert [x[0] for x in f.update(np.ones(3), np.full(3, 2.0), np.full(3, 3.0), 0.0, 0.0)] == [1.0, 2.0, 3.0]
    assert "estimator_frequencies" in check_controller({**v, "estimator_frequencies": [1.2]})


def test_a_held_report_stamped_with_its_period_is_given_its_capture_time_by_its_change():
    """The lock-step nodes: a new value is a sample captured `latency` before the period it arrives in."""
    clock = HeldSampleClock(0.04)
    assert clock.captured(np.zeros(3), 0.0) == 0.0  # the registration at first contact
    assert clock.captured(np.zeros(3), 0.02) == 0.0  # held
    assert clock.captured(np.full(3, 1e-4), 0.074) == pytest.approx(0.034)  # new: captured 40 ms before
    assert clock.captured(np.full(3, 1e-4), 0.08) == pytest.approx(0.034)
