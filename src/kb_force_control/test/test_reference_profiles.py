"""force_reference.profile: multisine (eq. 26, default), steps and random, each with exact Ḟd, F̈d."""
import math

import numpy as np
import pytest

from kb_common.spec import ConfigError, resolve
from kb_force_control.config import REFERENCE_PARAMS, check_reference, make_reference

pytestmark = pytest.mark.unit

T = np.linspace(0.0, 30.0, 30001)
H = 1e-5  # s, the central-difference step


def profile(name: str, **overrides):
    values = resolve(REFERENCE_PARAMS, {"profile": name, **overrides})
    assert check_reference(values) is None
    return make_reference(values)


def series(ref, times) -> np.ndarray:
    return np.array([ref.sample(t) for t in times])


@pytest.mark.parametrize("name", ["multisine", "steps", "random"])
def test_the_derivatives_are_those_of_fd(name):
    ref = profile(name)
    got = series(ref, T)
    ahead, behind = series(ref, T + H), series(ref, T - H)
    scale = np.abs(got).max(axis=0) + 1.0
    assert np.max(np.abs((ahead[:, 0] - behind[:, 0]) / (2 * H) - got[:, 1])) < 1e-4 * scale[1]
    assert np.max(np.abs((ahead[:, 1] - behind[:, 1]) / (2 * H) - got[:, 2])) < 1e-3 * scale[2]


@pytest.mark.simd
def test_the_default_is_eq_26():
    ref = make_reference(resolve(REFERENCE_PARAMS, {}))
    for t in (0.0, 1.3, 17.0):
        fd = 3 + 1.2 * math.sin(1.5 * t) + 0.5 * math.sin(t) + 0.8 * math.sin(2 * t)
        # numpy's sines and the C library's are each within 1 ulp of the exact one (2 ulp of 1 apart,
        # times the amplitudes' 2.5: 1.1e-15), and each sum of four terms rounds three times (half an
        # ulp of |Fd| < 8 each, both sums: 2.7e-15)
        assert ref.sample(t)[0] == pytest.approx(fd, rel=0.0, abs=4e-15)


def test_steps_hold_each_level_then_move_smoothly_to_the_next():
    ref = profile("steps", **{"steps.levels": [2.0, 4.0], "steps.hold": 1.0, "steps.edge": 0.5})
    assert ref.sample(0.5) == (2.0, 0.0, 0.0) and ref.sample(2.0) == (4.0, 0.0, 0.0)
    assert ref.sample(1.25)[0] == pytest.approx(3.0) and ref.sample(1.25)[1] == pytest.approx(2 * 1.875 / 0.5)
    assert ref.sample(3.5)[0] == 2.0  # cycles back to the first level
    edge = series(ref, np.linspace(1.0, 1.5, 501))
    assert np.all(np.diff(edge[:, 0]) >= 0) and abs(edge[0, 2]) < 1e-9 and abs(edge[-1, 2]) < 1e-9


def test_random_stays_within_its_bounds_is_seeded_and_band_limited():
    ref = profile("random", **{"random.bounds": [1.0, 5.0], "random.seed": 3})
    fd = series(ref, T)[:, 0]
    assert fd.min() >= 1.0 and fd.max() <= 5.0 and fd.max() - fd.min() > 1.0
    assert np.array_equal(fd, series(profile("random", **{"random.bounds": [1.0, 5.0], "random.seed": 3}), T)[:, 0])
    assert not np.array_equal(fd, series(profile("random", **{"random.bounds": [1.0, 5.0]}), T)[:, 0])
    assert max(ref.frequencies) <= 2.0


@pytest.mark.parametrize("overrides, message", [
    ({"profile": "ramp"}, "is not one of"), ({"random.bounds": [3.0, 1.0]}, "lo < hi"),
    ({"steps.levels": []}, "at least one level"), ({"steps.hold": 0.0}, "outside")])
def test_bad_profiles_are_refused_in_one_line(overrides, message):
    with pytest.raises(ConfigError, match=message):
        values = resolve(REFERENCE_PARAMS, overrides)
        reason = check_reference(values)
        if reason:
            raise ConfigError(reason)
