"""make_filter_batch equals N kalman.ForceFilter objects: estimates, dropout coasting, max_coast faults."""
import numpy as np
import pytest
from batch_equal import assert_close

from kb_force_control import config
from kb_force_control.batch.kalman import make_filter_batch
from kb_force_control.kalman import SensorFault

pytestmark = [pytest.mark.unit, pytest.mark.simd]

N = 12


def _params(rng):
    return [{"control_rate": float(rng.choice([500.0, 1000.0, 2000.0])), "jerk_density": 10 ** rng.uniform(4, 9),
             "measurement_std": 10 ** rng.uniform(-3, -1), "max_coast": int(rng.integers(0, 6)), "sensor_range": float(rng.choice([10.0, 100.0]))}
            for _ in range(N)]


def _single_step(f, z, ok):
    """(f_hat, f_hat_dot, fault message) of one single filter."""
    try:
        f_hat, f_dot = f.update(z if ok else None)
    except SensorFault as err:
        return None, None, str(err)
    return f_hat, f_dot, ""


class Twins:
    """The batch and its singles stepped together; faulted runs dropped from both (keep)."""

    def __init__(self, vs):
        self.batch = make_filter_batch(vs)
        self.singles = [config.make_filter(v) for v in vs]
        self.faults = 0

    def step(self, z, valid):
        f_hat, f_dot, fault, messages = self.batch.update(z, valid)
        ref = [_single_step(f, zi, ok) for f, zi, ok in zip(self.singles, z, valid)]
        assert messages == [r[2] for r in ref]
        assert np.array_equal(fault, [bool(r[2]) for r in ref])
        live = np.flatnonzero(~fault)
        assert_close(f_hat[live], [ref[i][0] for i in live], "f_hat")
        assert_close(f_dot[live], [ref[i][1] for i in live], "f_hat_dot")
        self.faults += int(fault.sum())
        self.batch.keep(live)
        self.singles = [self.singles[i] for i in live]
        return f_hat[live], live


def test_random_readings_with_dropouts_faults_and_readings_beyond_the_sensor_range():
    """Beyond the range (a finite 1e308 or 150 N, periods 300 to 360) a reading never enters the
    state, in both filters."""
    rng = np.random.default_rng(3)
    twins = Twins(_params(rng))
    for i in range(400):
        n = len(twins.singles)
        z = rng.normal(2.0, 0.5, (n, 3))
        valid = rng.random(n) > (0.6 if 200 <= i < 210 else 0.1)  # a burst of dropouts ends some runs
        z[~valid] = np.nan  # what a rejected reading looks like to the engine
        if 300 <= i < 360:
            z[valid & (rng.random(n) < 0.2), 2] = rng.choice([1e308, -1e308, 150.0])
        f_hat, _ = twins.step(z, valid)
        assert np.isfinite(f_hat).all() and np.abs(f_hat).max() < 20.0
    assert twins.faults > 0 and len(twins.singles) > 0


def test_closed_loop_with_a_toy_plant():
    """The estimate drives a 1-D force plant: Ḟ = 20·(Fd − F̂) on each axis, a few hundred periods."""
    rng = np.random.default_rng(4)
    vs = _params(rng)
    twins = Twins(vs)
    force, dt = np.zeros((N, 3)), 1.0 / np.array([v["control_rate"] for v in vs])
    for i in range(300):
        n = len(twins.singles)
        valid = rng.random(n) > 0.05
        f_hat, live = twins.step(force + rng.normal(0.0, 0.01, (n, 3)), valid)
        force, dt = force[live], dt[live]
        force = force + dt[:, None] * 20.0 * (3.0 * np.sin(i * 0.02) - f_hat)
