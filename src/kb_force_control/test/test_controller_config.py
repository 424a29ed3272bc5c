"""The controller's parameters (kb_force_control.config): its defaults are valid, and a set that breaks
a rule across parameters is refused naming the rule."""
import pytest

from kb_common.spec import resolve
from kb_force_control.config import CONTROLLER_PARAMS, FILTER_PARAMS, check_controller

pytestmark = pytest.mark.unit


def test_every_controller_default_is_valid():
    values = resolve(CONTROLLER_PARAMS, {})
    assert values["k"] == 0.5 and values["theta_hat_0"] == [0.04, 0.5, 50.0]
    assert check_controller(values) is None


@pytest.mark.parametrize("name", ["theta_hat_0", "theta_min", "theta_max"])
def test_a_theta_that_is_not_three_values_is_refused(name):
    values = resolve(CONTROLLER_PARAMS, {name: [1.0, 2.0]})
    assert check_controller(values) == f"{name} must have 3 values (θ̂1, θ̂2, θ̂3)"


def test_the_safety_functions_settings_are_read_only():
    """guard_enabled (the oscillation guard) looked switchable off live, which no safety function should be."""
    guard = [p for p in CONTROLLER_PARAMS if p.name.startswith("guard_")]
    assert {p.name for p in guard} >= {"guard_enabled", "guard_threshold", "guard_steps"}
    assert all(p.read_only for p in guard + [p for p in FILTER_PARAMS if p.name in ("max_coast", "sensor_range")])
