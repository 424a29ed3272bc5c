"""The oscillation guard: gain steps on a growing oscillation, then the safe stop; silent otherwise."""
import math

import numpy as np
import pytest

from kb_force_control.oscillation_guard import GuardSettings, OscillationGuard

SETTINGS = GuardSettings(enabled=True, window=0.01, threshold=8.0, factor=0.5, steps=2, hold=0.05)
T = 1e-3


def feed(guard, signal):
    return [(i * T, guard.observe(i * T, u, T)) for i, u in enumerate(signal)]


@pytest.mark.unit
def test_a_growing_nyquist_oscillation_steps_the_gain_then_stops():
    n = np.arange(400)
    actions = [(t, a) for t, a in feed(OscillationGuard(SETTINGS), 0.5 * np.exp(n / 50.0) * (-1.0) ** n) if a]
    actions = actions[:[a for _, a in actions].index("stop") + 1]  # the controller latches the stop there
    assert [a for _, a in actions] == ["soften", "soften", "stop"]
    first, second, stop = (t for t, _ in actions)
    assert first < 0.1 and second - first >= 0.05 and stop - second >= 0.05  # within tens of ms, then held


@pytest.mark.unit
def test_a_smooth_command_with_noise_never_acts():
    rng = np.random.default_rng(1)
    t = np.arange(5000) * T
    u = 10.0 * np.sin(2.0 * t) + rng.uniform(-1.0, 1.0, t.size)  # 2 rad/s, ±1 m/s² of noise
    guard = OscillationGuard(SETTINGS)
    assert not any(a for _, a in feed(guard, u)) and guard.summary() == "no gain step"


@pytest.mark.unit
def test_disabled_it_watches_but_never_acts():
    guard = OscillationGuard(GuardSettings(False, 0.01, 8.0, 0.5, 2, 0.05))
    n = np.arange(300)
    assert not any(a for _, a in feed(guard, 100.0 * (-1.0) ** n)) and guard.rms > 8.0


@pytest.mark.unit
@pytest.mark.parametrize("kw", [dict(window=0.0), dict(threshold=math.nan), dict(factor=1.0), dict(steps=-1)])
def test_bad_settings_are_refused(kw):
    with pytest.raises(ValueError, match="guard"):
        GuardSettings(**{**SETTINGS.__dict__, **kw})
