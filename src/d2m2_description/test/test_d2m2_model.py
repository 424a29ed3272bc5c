"""Tests of the D2M2 stand-in model helpers (paper eq. 2-5)."""
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from d2m2_description import model as dm

pytestmark = pytest.mark.unit

MODEL = dm.load_model()
Q_GENERIC = np.array([0.3, -0.8, 1.2, -0.5, 0.4])
V_GENERIC = np.array([0.7, -0.4, 0.9, 1.1, -0.6])


def _data():
    return MODEL.createData()


def _tip(q):
    return dm.tool_kinematics(MODEL, _data(), q, np.zeros(MODEL.nv))


def test_joint_names_and_tool_frame():
    assert tuple(MODEL.names)[1:] == dm.JOINT_NAMES
    assert MODEL.frames[dm.tool_frame_id(MODEL)].name == dm.TOOL_FRAME


def test_damping_read_from_urdf():
    joints = ET.parse(dm.URDF_PATH).getroot().findall("joint")
    revolute = [j for j in joints if j.get("type") == "revolute"]
    urdf = [float(j.find("dynamics").get("damping")) for j in revolute]
    np.testing.assert_allclose(MODEL.damping, urdf)
    assert np.all(MODEL.damping > 0.0) and np.all(MODEL.damping <= 0.05)


def test_link_inertias_physical():
    for inertia in list(MODEL.inertias)[1:]:
        assert 0.2 <= inertia.mass <= 2.0
        I = np.linalg.eigvalsh(inertia.inertia)
        assert np.all(I > 0.0) and I[0] + I[1] >= I[2]  # triangle inequality


@pytest.mark.parametrize("q", [Q_GENERIC, np.zeros(5)])
def test_mass_matrix_symmetric_positive_definite(q):
    M, _ = dm.dynamics_terms(MODEL, _data(), q, np.zeros(5))
    np.testing.assert_array_equal(M, M.T)
    assert np.all(np.linalg.eigvalsh(M) > 0.0)
    v = V_GENERIC
    kinetic = pin.computeKineticEnergy(MODEL, _data(), q, v)
    assert 0.5 * v @ M @ v == pytest.approx(kinetic, rel=1e-12)


def test_h_at_rest_is_gravity():
    _, h = dm.dynamics_terms(MODEL, _data(), Q_GENERIC, np.zeros(5))
    g = pin.computeGeneralizedGravity(MODEL, _data(), Q_GENERIC)
    np.testing.assert_allclose(h, g, atol=1e-12)
    assert np.linalg.norm(g) > 1.0


def test_mass_scale_scales_inertia_and_gravity():
    scaled = dm.load_model(mass_scale=1.3)
    M1, g1 = dm.dynamics_terms(MODEL, _data(), Q_GENERIC, np.zeros(5))
    M2, g2 = dm.dynamics_terms(scaled, scaled.createData(), Q_GENERIC, np.zeros(5))
    np.testing.assert_allclose(M2, 1.3 * M1, rtol=1e-12)
    np.testing.assert_allclose(g2, 1.3 * g1, rtol=1e-12, atol=1e-14)


def test_jacobian_matches_finite_differences():
    eps = 1e-6
    J = _tip(Q_GENERIC).J
    for i in range(5):
        dq = eps * np.eye(5)[i]
        plus, minus = _tip(Q_GENERIC + dq), _tip(Q_GENERIC - dq)
        np.testing.assert_allclose(J[:3, i], (plus.p - minus.p) / (2 * eps), atol=1e-8)
        omega = pin.log3(plus.R @ minus.R.T) / (2 * eps)  # world-aligned rotation rate
        np.testing.assert_allclose(J[3:, i], omega, atol=1e-8)


def test_twist_is_jacobian_times_velocity():
    tool = dm.tool_kinematics(MODEL, _data(), Q_GENERIC, V_GENERIC)
    twist = np.concatenate([tool.v_lin, tool.omega])
    np.testing.assert_allclose(twist, tool.J @ V_GENERIC, atol=1e-12)


def test_jdot_qdot_matches_finite_differences():
    eps = 1e-6
    tool = dm.tool_kinematics(MODEL, _data(), Q_GENERIC, V_GENERIC)
    J_plus = _tip(Q_GENERIC + eps * V_GENERIC).J
    J_minus = _tip(Q_GENERIC - eps * V_GENERIC).J
    fd = (J_plus - J_minus) @ V_GENERIC / (2 * eps)  # d/dt (J q̇) along q̈ = 0
    np.testing.assert_allclose(tool.Jdot_qdot, fd, atol=1e-7)
    assert np.linalg.norm(tool.Jdot_qdot) > 0.1


def _task(q, v):
    data = _data()
    M, h = dm.dynamics_terms(MODEL, data, q, v)
    tool = dm.tool_kinematics(MODEL, data, q, v)
    rows = list(dm.TASK_ROWS)
    return M, h, tool.J[rows], tool.Jdot_qdot[rows]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_feedback_linearization_gives_commanded_task_acceleration(seed):
    """Eq. 4-5: F = Mx·u + bias, tau = Jᵀ F  =>  J q̈ + J̇q̇ = u.

    q̈ comes from ABA, independent of the CRBA-based M used to build Mx."""
    rng = np.random.default_rng(seed)
    q = dm.working_pose(MODEL, _data(), dm.WORKING_TIP) + 0.2 * rng.standard_normal(5)
    v = rng.standard_normal(5)
    u = rng.standard_normal(5)
    M, h, J, Jd = _task(q, v)
    Mx, bias = dm.operational_space(M, h, J, Jd)
    tau = dm.joint_torque(J, Mx @ u + bias)
    qddot = pin.aba(MODEL, _data(), q, v, tau)
    np.testing.assert_allclose(J @ qddot + Jd, u, atol=1e-9)


def test_feedback_linearization_with_friction_compensation():
    M, h, J, Jd = _task(Q_GENERIC, V_GENERIC)
    Mx, bias = dm.operational_space(M, h, J, Jd)
    u = np.array([0.1, -0.2, 0.3, 1.0, -1.0])
    tau = J.T @ (Mx @ u + bias) + MODEL.damping * V_GENERIC
    qddot = dm.forward_dynamics(MODEL, _data(), Q_GENERIC, V_GENERIC, tau)
    np.testing.assert_allclose(J @ qddot + Jd, u, atol=1e-9)


def test_operational_space_mass_on_sub_task():
    M, h, J, Jd = _task(Q_GENERIC, V_GENERIC)
    Mx, _ = dm.operational_space(M, h, J[:3], Jd[:3])
    np.testing.assert_allclose(Mx, np.linalg.inv(J[:3] @ np.linalg.inv(M) @ J[:3].T), rtol=1e-10)
    assert np.all(np.linalg.eigvalsh(Mx) > 0.0)


def test_operational_space_refuses_a_singular_task_jacobian():
    M, h, J, Jd = _task(Q_GENERIC, V_GENERIC)
    J = J.copy()
    J[4] = J[3]  # two task rows the same: J M⁻¹ Jᵀ is singular
    with pytest.raises(np.linalg.LinAlgError, match="task Jacobian is singular"):
        dm.operational_space(M, h, J, Jd)


def test_joint_torque_is_virtual_work_dual():
    J = _tip(Q_GENERIC).J
    wrench = np.array([1.0, -2.0, 3.0, 0.1, 0.2, -0.3])
    tau = dm.joint_torque(J, wrench)
    assert tau @ V_GENERIC == pytest.approx(wrench @ (J @ V_GENERIC), rel=1e-12)


TIPS = [dm.WORKING_TIP, np.array([0.35, 0.06, 0.12]), np.array([0.45, -0.05, 0.2])]


@pytest.mark.parametrize("p_tip", TIPS)
def test_working_pose_reaches_tip_with_tool_down(p_tip):
    q = dm.working_pose(MODEL, _data(), p_tip)
    tool = _tip(q)
    np.testing.assert_allclose(tool.p, p_tip, atol=1e-9)
    np.testing.assert_allclose(tool.R[:, 2], [0.0, 0.0, -1.0], atol=1e-9)
    assert np.all(q >= MODEL.lowerPositionLimit) and np.all(q <= MODEL.upperPositionLimit)


def test_working_pose_is_well_conditioned():
    q = dm.working_pose(MODEL, _data(), dm.WORKING_TIP)
    J = _tip(q).J[list(dm.TASK_ROWS)]
    assert np.linalg.cond(J) < 15.0


def test_working_pose_unreachable_raises():
    with pytest.raises(ValueError, match="did not converge.*out of reach"):
        dm.working_pose(MODEL, _data(), [1.5, 0.0, 0.15])


def test_load_model_missing_file_raises(tmp_path):
    with pytest.raises(FileNotFoundError, match="URDF not found"):
        dm.load_model(tmp_path / "missing.urdf")


def test_load_model_rejects_bad_mass_scale():
    with pytest.raises(ValueError, match="mass_scale"):
        dm.load_model(mass_scale=0.0)
