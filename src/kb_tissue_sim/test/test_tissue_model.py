"""Kelvin-Boltzmann model (eq. 1, 6, 9, 27) against hand-computed values."""
import math

import pytest

from kb_tissue_sim.tissue_models.kelvin_boltzmann import KelvinBoltzmann

pytestmark = pytest.mark.unit

PAPER = KelvinBoltzmann(alpha=0.0567, beta=30.705, gamma=100.65)  # eq. 27


def test_from_springs_matches_eq6():
    t = KelvinBoltzmann.from_springs(k1=200.0, k2=50.0, b=10.0)
    assert t.alpha == pytest.approx(10.0 / 250.0)
    assert t.beta == pytest.approx(10.0 * 50.0 / 250.0)
    assert t.gamma == pytest.approx(200.0 * 50.0 / 250.0)


def test_theta_of_the_paper_tissue():
    th1, th2, th3 = PAPER.theta
    assert th1 == pytest.approx(0.0567 / 30.705)  # 0.00185
    assert th2 == pytest.approx(1 / 30.705)  # 0.0326
    assert th3 == pytest.approx(100.65 / 30.705)  # 3.28
    assert (round(th1, 5), round(th2, 4), round(th3, 2)) == (0.00185, 0.0326, 3.28)


def test_force_rate_is_eq6_solved_for_fe_dot():
    # Fe = γ xc + β ẋc − α Ḟe  =>  Ḟe = (γ xc + β ẋc − Fe)/α
    assert PAPER.force_rate(1.0, 0.02, 0.01) == pytest.approx((100.65 * 0.02 + 30.705 * 0.01 - 1.0) / 0.0567)


def test_step_with_constant_drive_is_the_exact_exponential():
    dt = 0.01
    got = PAPER.step(f_e=1.0, drive_0=3.0, drive_1=3.0, dt=dt)
    assert got == pytest.approx(3.0 + (1.0 - 3.0) * math.exp(-dt / 0.0567), rel=1e-12)


def test_step_with_a_ramp_follows_the_ramp_with_lag_alpha():
    # drive g(t) = m t: the steady solution is F = m (t − α); start on it, stay on it.
    m, dt, t0 = 5.0, 0.003, 1.0
    f0 = m * (t0 - PAPER.alpha)
    got = PAPER.step(f0, m * t0, m * (t0 + dt), dt)
    assert got == pytest.approx(m * (t0 + dt - PAPER.alpha), rel=1e-12)


def test_step_converges_to_fine_euler_integration():
    f, fe, g0, g1, dt = 0.2, 0.2, 0.0, 2.0, 0.01
    n = 100000
    for i in range(n):
        g = g0 + (g1 - g0) * (i + 0.5) / n
        fe += dt / n * (g - fe) / PAPER.alpha
    assert PAPER.step(f, g0, g1, dt) == pytest.approx(fe, rel=1e-5)


def test_contact_is_unilateral():
    assert PAPER.step(f_e=0.1, drive_0=-5.0, drive_1=-5.0, dt=0.1) == 0.0


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_non_physical_parameters_are_refused(bad):
    with pytest.raises(ValueError, match="alpha"):
        KelvinBoltzmann(alpha=bad, beta=1.0, gamma=1.0)
