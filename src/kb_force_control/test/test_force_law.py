"""The adaptive force law (eq. 10-17) against hand-computed values (its closed loop in 1-D: kb_suite's
test_force_law_in_a_loop.py)."""
import math

import numpy as np
import pytest

from kb_force_control.force_law import ForceInputs
from kb_force_control.kb_adaptive import AdaptiveForceLaw, ForceGains

pytestmark = pytest.mark.unit

INPUTS = ForceInputs(f_e=2.0, f_e_dot=1.0, f_d=3.0, f_d_dot=0.5, f_d_ddot=-0.2, x_dot=0.01, x_t_dot=0.02,
                     x_t_ddot=0.3)


def law(k=3.0, a=0.5, L=(0.0, 0.0, 0.0), regressor="sliding", theta=(0.04, 0.5, 50.0), **kw):
    return AdaptiveForceLaw(ForceGains(k=k, a=a, L=L, regressor=regressor, **kw), theta)


def test_u_s_and_delta_f_by_hand():
    out = law().update(INPUTS, 0.001)
    delta_f = 2.0 - 3.0  # eq. 10
    f_s_dot = 0.5 - 0.5 * delta_f  # eq. 11: 1.0
    f_s_ddot = -0.2 - 0.5 * (1.0 - 0.5)  # -0.45
    s = (1.0 - 0.5) + 0.5 * delta_f  # eq. 12: 0.0
    u = -0.3 - 50.0 * (0.01 + 0.02) + 0.04 * f_s_ddot + 0.5 * f_s_dot - 3.0 * s  # eq. 14
    assert out.delta_f == pytest.approx(delta_f)
    assert out.s == pytest.approx(s)
    assert out.u == pytest.approx(u)


def test_update_laws_by_hand_sliding_regressor():
    m = ForceInputs(f_e=2.0, f_e_dot=2.0, f_d=3.0, f_d_dot=0.5, f_d_ddot=-0.2, x_dot=0.01, x_t_dot=0.02,
                    x_t_ddot=0.0)
    rule = law(L=(0.2, 0.3, 1.5))
    out = rule.update(m, 0.01)
    s = (2.0 - 0.5) + 0.5 * (2.0 - 3.0)  # 1.0
    f_s_ddot = -0.2 - 0.5 * 1.5
    f_s_dot = 0.5 - 0.5 * (-1.0)
    expected = np.array([0.04 - 0.01 * 0.2 * s * f_s_ddot,  # eq. 15
                         0.5 - 0.01 * 0.3 * s * f_s_dot,  # eq. 16
                         50.0 + 0.01 * 1.5 * s * 0.03])  # eq. 17
    assert out.theta_hat == pytest.approx([0.04, 0.5, 50.0])  # u used the estimate before the update
    assert rule.theta_hat == pytest.approx(expected)


def test_reference_regressor_uses_the_desired_derivatives():
    m = ForceInputs(f_e=2.0, f_e_dot=2.0, f_d=3.0, f_d_dot=0.5, f_d_ddot=-0.2, x_dot=0.0, x_t_dot=0.0,
                    x_t_ddot=0.0)
    rule = law(L=(0.2, 0.3, 0.0), regressor="reference")
    rule.update(m, 0.01)
    assert rule.theta_hat[:2] == pytest.approx([0.04 - 0.01 * 0.2 * 1.0 * -0.2, 0.5 - 0.01 * 0.3 * 1.0 * 0.5])


def test_fixed_parameters_never_change():
    rule = law()
    for _ in range(100):
        rule.update(INPUTS, 0.001)
    assert rule.theta_hat == pytest.approx([0.04, 0.5, 50.0])


def test_projection_bounds_the_estimates_and_configure_keeps_them():
    rule = law(L=(1e6, 0.0, 0.0), theta_min=(-0.1, -1.0, -1.0), theta_max=(0.1, 1.0, 100.0))
    rule.update(ForceInputs(0.0, 5.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0), 0.01)  # θ̂1 pushed far up (eq. 15)
    assert rule.theta_hat[0] == pytest.approx(0.1)
    rule.configure(ForceGains(k=1.0, a=0.5, L=(0.0, 0.0, 0.0)))
    assert rule.theta_hat[0] == pytest.approx(0.1) and rule.gains.k == 1.0


@pytest.mark.parametrize("kw", [dict(k=-1.0), dict(a=math.nan), dict(L=(0.1, 0.1)), dict(regressor="magic"),
                                dict(theta_min=(1.0, 0.0, 0.0), theta_max=(0.0, 1.0, 1.0))])
def test_bad_gains_are_refused(kw):
    base = dict(k=1.0, a=1.0, L=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError):
        ForceGains(**{**base, **kw})


def test_bad_initial_estimates_are_refused():
    with pytest.raises(ValueError, match="theta_hat_0"):
        law(theta=(0.1, math.inf, 1.0))


