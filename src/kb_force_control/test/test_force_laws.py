"""The controller's force laws (law parameter): hand-computed values and validation (their closed loops:
kb_suite's test_force_laws_in_a_loop.py)."""
import pytest

from kb_common.spec import resolve
from kb_force_control.admittance import AdmittanceGains, AdmittanceLaw
from kb_force_control.config import CONTROLLER_PARAMS, check_controller
from kb_force_control.elastic_adaptive import ElasticAdaptiveLaw, ElasticGains
from kb_force_control.force_law import ForceInputs
from kb_force_control.laws import law_gains, make_law
from kb_force_control.pi_force import PIForceLaw, PIGains

M = ForceInputs(f_e=2.0, f_e_dot=1.0, f_d=3.0, f_d_dot=0.5, f_d_ddot=-0.2, x_dot=0.01, x_t_dot=0.02, x_t_ddot=0.3,
                x_c=0.04)


def values(**changes):
    return resolve(CONTROLLER_PARAMS, changes)


@pytest.mark.unit
def test_kb_fixed_ignores_the_adaptation_gains_and_kb_true_uses_the_true_theta():
    fixed = make_law(values(law="kb_fixed", L1=5.0))
    for _ in range(100):
        fixed.update(M, 1e-3)
    assert fixed.theta_hat == pytest.approx([0.04, 0.5, 50.0])
    true = make_law(values(law="kb_true", tissue_alpha=0.1, tissue_beta=20.0, tissue_gamma=50.0))
    assert true.theta_hat == pytest.approx([0.1 / 20.0, 1 / 20.0, 50.0 / 20.0])


@pytest.mark.unit
def test_elastic_adaptive_by_hand():
    rule = ElasticAdaptiveLaw(ElasticGains(k=0.5, a=0.5, L=0.2, c_0=0.02, c_min=1e-4, c_max=1.0))
    out = rule.update(M, 0.01)
    s, f_s_ddot = (1.0 - 0.5) + 0.5 * (2.0 - 3.0), -0.2 - 0.5 * (1.0 - 0.5)
    assert out.u == pytest.approx(-0.3 + 0.02 * f_s_ddot - 0.5 * s)
    assert rule.c_hat == pytest.approx(0.02 - 0.01 * 0.2 * s * -0.2)
    rule.configure(ElasticGains(k=0.5, a=0.5, L=0.2, c_0=0.05, c_min=0.03, c_max=1.0))
    assert rule.c_hat == 0.03  # projected into the new bounds


@pytest.mark.unit
def test_admittance_by_hand_and_it_integrates_the_force_error():
    rule = AdmittanceLaw(AdmittanceGains(mass=2.0, damping=4.0, stiffness=0.0, kp=100.0, kd=20.0))
    out = rule.update(M, 0.01)
    x_a_ddot = (3.0 - 2.0) / 2.0
    assert out.u == pytest.approx(x_a_ddot - 0.3 + 20.0 * (0.0 - 0.03) + 100.0 * (0.0 - 0.04))
    assert rule.x_a_dot == pytest.approx(0.01 * x_a_ddot) and rule.x_a == pytest.approx(0.01 * 0.01 * x_a_ddot)


@pytest.mark.unit
def test_pi_by_hand():
    rule = PIForceLaw(PIGains(kp=0.1, ki=0.5, kv=300.0))
    rule.update(M, 0.01)
    out = rule.update(M, 0.01)
    assert out.u == pytest.approx(-0.3 + 300.0 * (0.1 * 1.0 + 0.5 * 0.01 * 1.0 - 0.03))


@pytest.mark.unit
@pytest.mark.parametrize("changes, reason", [
    (dict(law="magic"), "is not one of"),
    (dict(law="elastic_adaptive", elastic_c0=2.0), "elastic_c_min <= elastic_c0"),
    (dict(id_min=[1.0, 1.0, 1.0], id_max=[0.5, 2.0, 2.0]), "id_min must be below id_max"),
    (dict(law="kb_identified", theta_hat_0=[0.04, -0.5, 50.0]), "θ̂2"),
    (dict(projection="physical", theta_max=[1e-5, 10.0, 200.0]), "theta_floor"),
])
def test_bad_law_parameters_are_refused_with_a_reason(changes, reason):
    try:
        v = values(**changes)
    except Exception as err:  # a refusal of the value itself (choices, range)
        assert reason in str(err)
        return
    assert reason in (check_controller(v) or "")


@pytest.mark.unit
def test_live_gains_keep_the_laws_state():
    v = values(law="elastic_adaptive")
    rule = make_law(v)
    rule.update(M, 0.01)
    c = rule.c_hat
    rule.configure(law_gains({**v, "k": 2.0}))
    assert rule.c_hat == c and rule.gains.k == 2.0


