"""The 3-axis Kalman force filter (filterpy): convergence, rate estimate, live retune."""
import warnings

import numpy as np
import pytest

from kb_force_control.kalman import ForceFilter, SensorFault

pytestmark = pytest.mark.unit

DT = 0.001


def test_constant_force_is_estimated_with_zero_rate():
    f = ForceFilter(DT, jerk_density=1e8, measurement_std=0.0058)
    rng = np.random.default_rng(0)
    for _ in range(3000):
        f_hat, f_dot = f.update(np.array([0.0, -1.0, 2.0]) + rng.uniform(-0.01, 0.01, 3))
    assert f_hat == pytest.approx([0.0, -1.0, 2.0], abs=0.01)
    assert np.all(np.abs(f_dot) < 5.0)  # a fast filter: its rate is noisy but centred


def test_ramp_rate_is_tracked_without_noise():
    f = ForceFilter(DT, jerk_density=1e8, measurement_std=0.0058)
    for i in range(2000):
        f_hat, f_dot = f.update(np.array([0.0, 0.0, 3.0 * i * DT]))
    assert f_dot[2] == pytest.approx(3.0, rel=1e-3)
    assert f_hat[2] == pytest.approx(3.0 * 1999 * DT, abs=1e-4)


def test_a_slower_filter_smooths_the_rate_more():
    rng = np.random.default_rng(1)
    z = rng.uniform(-0.01, 0.01, (4000, 3)) + 2.0
    spreads = []
    for q in (1e8, 1e4):
        f = ForceFilter(DT, q, 0.0058)
        rates = np.array([f.update(zi)[1][2] for zi in z])
        spreads.append(rates[1000:].std())
    assert spreads[1] < spreads[0] / 5


def test_retune_keeps_the_state():
    f = ForceFilter(DT, 1e8, 0.0058)
    for _ in range(500):
        f.update(np.array([0.0, 0.0, 1.5]))
    x_before = f.kf.x.copy()
    f.retune(1e6, 0.01)
    assert np.array_equal(f.kf.x, x_before)
    assert f.kf.R[0, 0] == pytest.approx(1e-4)


@pytest.mark.parametrize("args", [(0.0, 1e8, 0.01), (DT, 0.0, 0.01), (DT, 1e8, -1.0)])
def test_bad_settings_are_refused(args):
    with pytest.raises(ValueError):
        ForceFilter(*args)


def test_the_steady_state_filter_gives_the_full_filters_estimates_bit_for_bit():
    """Once K and P stop changing it uses filterpy's steady-state predict/update; a coasted period
    and a retune go back to the full filter. A plain filterpy filter, always full, must agree exactly.
    (The paper's settings converge bit for bit; some, e.g. measurement_std 0.0058, keep flipping a
    last bit of P and stay on the full filter.)"""
    std = 0.01 / np.sqrt(3)  # the paper's: uniform noise of ±0.01 N
    f = ForceFilter(DT, jerk_density=1e8, measurement_std=std)
    full = ForceFilter(DT, jerk_density=1e8, measurement_std=std)
    full._correct = lambda z: (full.kf.predict(), full.kf.update(z))  # never steady
    rng = np.random.default_rng(3)
    steady = []
    for i in range(3000):
        z = None if i in (1500, 1501) else 2.0 + np.sin(i * DT) + rng.uniform(-0.01, 0.01, 3)
        if i == 2200:
            f.retune(5e7, 0.004)
            full.retune(5e7, 0.004)
        a, b = f.update(z), full.update(z)
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]), i
        steady.append(f.steady)
    assert steady[1499] and not steady[1502] and steady[2199] and not steady[2200] and steady[-1]


def test_a_finite_reading_beyond_the_sensor_range_is_coasted_over_without_a_numpy_warning():
    """One raw reading of 1e308 N overflowed the filter's state (non-finite estimates ever after)."""
    f = ForceFilter(DT, jerk_density=1e8, measurement_std=0.0058, sensor_range=100.0)
    for _ in range(200):
        f.update(np.array([0.0, 0.0, 2.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a numpy RuntimeWarning fails the test
        f.update(np.array([0.0, 0.0, 1e308]))
        for _ in range(50):
            f_hat, f_dot = f.update(np.array([0.0, 0.0, 2.0]))
    assert f.coasted == 1 and not f.faulted
    assert f_hat == pytest.approx([0.0, 0.0, 2.0], abs=0.01) and np.isfinite(f_dot).all()


def test_a_state_that_is_not_finite_is_a_sensor_fault():
    f = ForceFilter(DT, jerk_density=1e8, measurement_std=0.0058)
    f.kf.x[0, 0] = np.inf  # as an arithmetic overflow would leave it
    assert f.faulted
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(SensorFault, match="state is not finite"):
            f.update(np.array([0.0, 0.0, 2.0]))
