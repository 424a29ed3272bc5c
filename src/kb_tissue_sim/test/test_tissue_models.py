"""The tissue models tissue_sim.model selects, against closed-form step, ramp and sine responses,
stepped as TissueContact steps them (drive, then step, once a period)."""
import math

import numpy as np
import pytest

from kb_common.spec import ConfigError, resolve
from kb_tissue_sim.config import TISSUE_PARAMS, make_tissue
from kb_tissue_sim.tissue_models import NAMES, make_model
from kb_tissue_sim.tissue_models.elastic import Elastic
from kb_tissue_sim.tissue_models.hunt_crossley import HuntCrossley
from kb_tissue_sim.tissue_models.kelvin_boltzmann import KelvinBoltzmann
from kb_tissue_sim.tissue_models.kelvin_voigt import KelvinVoigt
from kb_tissue_sim.tissue_models.maxwell import Maxwell

pytestmark = pytest.mark.unit

DT = 1e-3  # s, the control period


def simulate(model, x_c, x_c_dot, dt=DT) -> np.ndarray:
    """F at each stamp for the compression xc (m) and its rate (m/s) given at each stamp; F(0) = 0."""
    f, drive_0, out = 0.0, None, []
    for x, xd in zip(x_c, x_c_dot):
        drive = model.drive(x, xd)
        f = 0.0 if drive_0 is None else model.step(f, drive_0, drive, dt)
        drive_0 = drive
        out.append(f)
    return np.array(out)


T = np.arange(2000) * DT


def test_elastic_step_and_ramp_are_k_times_xc_and_nothing_out_of_contact():
    m = Elastic(100.0)
    f = simulate(m, np.full(T.size, 0.01), np.zeros(T.size))
    assert np.allclose(f[1:], 1.0, rtol=0, atol=1e-12)
    ramp = 0.02 * T - 0.01  # out of contact for the first half second
    f = simulate(m, ramp, np.full(T.size, 0.02))
    assert np.all(f[ramp <= 0] == 0.0)
    assert np.allclose(f[ramp > 0], 100.0 * ramp[ramp > 0], rtol=1e-12)


def test_kelvin_voigt_sine_is_k_xc_plus_b_xc_dot_and_never_pulls():
    m, w, a = KelvinVoigt(100.0, 30.0), 2 * math.pi * 1.2, 0.005
    x, xd = a * np.sin(w * T), a * w * np.cos(w * T)
    f = simulate(m, x, xd)
    expected = np.where(x > 0, np.maximum(100.0 * x + 30.0 * xd, 0.0), 0.0)
    expected[0] = 0.0  # first contact
    assert np.allclose(f, expected, rtol=1e-12, atol=1e-15)
    assert f.min() == 0.0 and (f[(x > 0) & (100.0 * x + 30.0 * xd < 0)] == 0.0).all()


def test_hunt_crossley_ramp_is_xc_to_the_n_times_k_plus_lambda_v():
    m, v = HuntCrossley(500.0, 6000.0, 1.5), 0.01
    x = v * T
    f = simulate(m, x, np.full(T.size, v))
    assert np.allclose(f, x**1.5 * (500.0 + 6000.0 * v), rtol=1e-12)


def test_maxwell_ramp_is_the_exact_exponential_charge():
    m, v = Maxwell(100.0, 20.0), 0.01  # τ = b/k = 0.2 s
    f = simulate(m, v * T, np.full(T.size, v))
    assert np.allclose(f, 20.0 * v * (1 - np.exp(-T * 100.0 / 20.0)), rtol=1e-12, atol=1e-15)


def test_maxwell_relaxes_to_zero_under_a_held_compression():
    m = Maxwell(100.0, 20.0)
    x = np.minimum(T, 0.5) * 0.02
    f = simulate(m, x, np.where(T < 0.5, 0.02, 0.0))
    assert f[T == 0.5][0] > 0.3 and f[-1] == pytest.approx(f[500] * math.exp(-1.499 * 5.0), rel=1e-3)


@pytest.mark.parametrize("model, tau, b", [(Maxwell(100.0, 20.0), 0.2, 20.0),
                                           (KelvinBoltzmann(0.0567, 30.705, 1e-6), 0.0567, 30.705)])
def test_first_order_sine_steady_state(model, tau, b):
    # τḞ + F = b·ẋc with ẋc = v0 + A·ω·cos ωt (a creep keeps F > 0): once settled,
    # F = b·v0 + b·A·ω·(cos ωt + ωτ·sin ωt)/(1 + (ωτ)²); Kelvin-Boltzmann with γ ≈ 0 is the same lag
    w, a, v0 = 2 * math.pi * 1.2, 0.02, 0.2
    t = np.arange(20000) * DT
    f = simulate(model, 0.05 + v0 * t + a * np.sin(w * t), v0 + a * w * np.cos(w * t))
    expected = b * v0 + b * a * w * (np.cos(w * t) + w * tau * np.sin(w * t)) / (1 + (w * tau) ** 2)
    settled = t > 10 * tau + 1.0
    assert np.max(np.abs(f[settled] - expected[settled])) < 1e-4 * b * a * w


@pytest.mark.parametrize("cls, args, name", [
    (KelvinVoigt, (0.0, 1.0), "stiffness"), (KelvinVoigt, (1.0, math.nan), "damping"),
    (Maxwell, (math.inf, 1.0), "stiffness"), (Elastic, (-1.0,), "stiffness"),
    (HuntCrossley, (1.0, 1.0, 0.5), "exponent"), (HuntCrossley, (1.0, 0.0, 1.5), "damping")])
def test_non_physical_parameters_are_refused_with_their_name(cls, args, name):
    with pytest.raises(ValueError, match=name):
        cls(*args)


def test_every_model_is_built_from_its_nested_parameters_and_kelvin_boltzmann_is_the_default():
    defaults = resolve(TISSUE_PARAMS, {})
    assert defaults["model"] == NAMES[0] == "kelvin_boltzmann"
    assert make_model(defaults) == KelvinBoltzmann(0.0567, 30.705, 100.65)
    v = resolve(TISSUE_PARAMS, {"model": "hunt_crossley", "hunt_crossley.exponent": 2.0})
    assert make_tissue(v).tissue == HuntCrossley(581.0, 5910.0, 2.0)
    for name in NAMES:
        assert type(make_model({**defaults, "model": name})).__module__.endswith(name)


@pytest.mark.parametrize("overrides, message", [
    ({"model": "hooke"}, "is not one of"), ({"kelvin_voigt.stiffness": -5.0}, "outside"),
    ({"hunt_crossley.exponent": 7.0}, "outside"), ({"maxwell.damping": math.nan}, "finite")])
def test_bad_model_parameters_are_refused_in_one_line(overrides, message):
    with pytest.raises(ConfigError, match=message):
        resolve(TISSUE_PARAMS, overrides)
