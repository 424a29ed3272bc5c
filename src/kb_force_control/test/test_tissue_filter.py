"""The controller's tissue filter fed a held, sampled tracker position: the sampled mode against
the continuous one (tissue_filter.py), its stability, and its parameter."""
import math

import numpy as np
import pytest

from kb_common.spec import ConfigError, resolve
from kb_force_control.config import CONTROLLER_PARAMS, check_controller, make_tissue_filter
from kb_force_control.tissue_filter import SampledMotionFilter, TissueMotionFilter, correct, predict

pytestmark = pytest.mark.unit

DT, RATE = 1e-3, 30.0  # s, the control period; Hz, the tracker's
W = 2 * math.pi * 1.2  # rad/s, the heartbeat
HARMONICS = ((1, 1.0), (2, 0.4), (3, 0.2))  # tissue_sim's heart_harmonics


def heartbeat(t, harmonics=HARMONICS):
    """2 mm at 1.2 Hz with its harmonics: position (m), velocity (m/s), acceleration (m/s²)."""
    terms = [(n * W, 0.002 * x) for n, x in harmonics]
    return (sum(a * np.sin(w * t) for w, a in terms), sum(a * w * np.cos(w * t) for w, a in terms),
            sum(-a * w * w * np.sin(w * t) for w, a in terms))


def sinusoid(t):
    return heartbeat(t, ((1, 1.0),))


def held(i, signal):
    """The tracker's report at period i (kb_tissue_sim.tracker at RATE): the true position at the
    first period at or after the newest multiple of 1/RATE, held."""
    return signal(captured(i))[0]


def captured(i):
    """When the sample held at period i was taken, s."""
    return math.ceil(math.floor(i * DT * RATE + 1e-9) / (RATE * DT) - 1e-9) * DT


def run(f, signal, seconds=6.0):
    """(truth, estimates) per period: (p, v, a) of axis 0 each."""
    out = []
    for i in range(round(seconds / DT)):
        estimate = f.update(np.full(3, held(i, signal)), np.zeros(3), np.zeros(3), captured(i), i * DT)
        out.append((signal(i * DT), [x[0] for x in estimate]))
    return np.array(out)


def rms_errors(f, signal, settle=2.0):
    """RMS error of v̂ (m/s) and â (m/s²) after settle s."""
    out = run(f, signal)[round(settle / DT):]
    return np.sqrt(np.mean(np.square(out[:, 1, 1:] - out[:, 0, 1:]), axis=0))


@pytest.mark.parametrize("signal, factors", [(sinusoid, (4.0, 2.5)), (heartbeat, (1.4, 1.1))])
def test_the_sampled_mode_estimates_a_held_heartbeat_better_than_the_continuous(signal, factors):
    """Measured at 10 Hz (kb_run's bandwidth): v̂, â RMS errors 5.0x, 2.9x smaller on the sinusoid,
    1.56x, 1.20x on the heartbeat with harmonics."""
    continuous = rms_errors(TissueMotionFilter(10.0, DT), signal)
    sampled = rms_errors(SampledMotionFilter(10.0, DT), signal)
    assert np.all(continuous / sampled > factors), (continuous, sampled)


def test_the_sampled_mode_tracks_a_constant_acceleration_exactly_after_its_transient():
    def parabola(t):
        return 0.01 + 0.02 * t + 0.5 * 0.3 * t * t, 0.02 + 0.3 * t, 0.3
    out = run(SampledMotionFilter(5.0, DT), parabola, seconds=3.0)[2000:]
    np.testing.assert_allclose(out[:, 1], out[:, 0], rtol=1e-9, atol=1e-12)
    continuous = run(TissueMotionFilter(5.0, DT), parabola, seconds=3.0)[2000:]
    assert np.max(np.abs(continuous[:, 1, 1] - continuous[:, 0, 1])) > 1e-3  # the hold fools it


@pytest.mark.parametrize("bandwidth", [0.01, 1.0, 10.0, 100.0, 1000.0])
@pytest.mark.parametrize("ts", [DT, 0.034, 0.5])
def test_the_sampled_modes_poles_are_a_triple_pole_inside_the_unit_circle(bandwidth, ts):
    w = 2 * math.pi * bandwidth
    columns = [correct(predict(tuple(np.eye(3)[j]), ts), 0.0, w, ts) for j in range(3)]  # the error's map
    theta = math.exp(-w * ts)
    np.testing.assert_allclose(np.poly(np.array(columns).T), np.poly([theta] * 3), atol=1e-9)
    assert 0.0 <= theta < 1.0


def values(**changes):
    return resolve(CONTROLLER_PARAMS, changes)


def test_a_bad_mode_is_refused_and_only_the_continuous_mode_bounds_the_bandwidth():
    with pytest.raises(ConfigError,
                       match=r"tissue_filter_mode='kalman' is not one of \['continuous', 'sampled', 'harmonic'\]"):
        values(tissue_filter_mode="kalman")
    assert "forward-Euler" in check_controller(values(tissue_filter_bandwidth=100.0))
    assert check_controller(values(tissue_filter_bandwidth=100.0, tissue_filter_mode="sampled")) is None


def test_the_sampled_mode_passes_the_exact_trackers_report_through_at_bandwidth_0():
    f = make_tissue_filter(values(tissue_filter_mode="sampled"))
    assert isinstance(f, SampledMotionFilter)
    assert [x[0] for x in f.update(np.ones(3), np.full(3, 2.0), np.full(3, 3.0), 0.0, 0.0)] == [1.0, 2.0, 3.0]
