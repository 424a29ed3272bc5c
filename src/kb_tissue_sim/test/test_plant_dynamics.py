"""Tests of the D2M2 plant integrator (paper eq. 2)."""
import numpy as np
import pinocchio as pin
import pytest

from d2m2_description import model as dm
from kb_tissue_sim.dynamics import PlantState, step

pytestmark = pytest.mark.unit

MODEL = dm.load_model()
DATA = MODEL.createData()
Q_WORK = dm.working_pose(MODEL, DATA, dm.WORKING_TIP)
ZERO3 = np.zeros(3)


def _gravity(model, q):
    return pin.computeGeneralizedGravity(model, model.createData(), q).copy()


def _energy(model, data, state):
    kinetic = pin.computeKineticEnergy(model, data, state.q, state.v)
    return kinetic + pin.computePotentialEnergy(model, data, state.q)


def test_gravity_torque_holds_still():
    state = PlantState(Q_WORK.copy(), np.zeros(5))
    tau = _gravity(MODEL, Q_WORK)
    for _ in range(1000):  # 1 s at 1 kHz
        state = step(MODEL, DATA, state, tau, ZERO3, 1e-3, 1)
    np.testing.assert_allclose(state.q, Q_WORK, atol=1e-12)
    np.testing.assert_allclose(state.v, 0.0, atol=1e-12)


def test_step_returns_new_state_without_mutating_input():
    q0, v0 = Q_WORK.copy(), np.ones(5)
    state = PlantState(q0, v0)
    step(MODEL, DATA, state, np.zeros(5), ZERO3, 1e-3, 2)
    np.testing.assert_array_equal(state.q, Q_WORK)
    np.testing.assert_array_equal(state.v, np.ones(5))


def test_contact_force_pushes_tip_along_force():
    """Force applied by the tissue on the tip, gravity compensated, from rest:
    q(dt) ≈ q0 + ½·dt²·M⁻¹ J_linᵀ f, and the tip moves with positive work along f."""
    f = np.array([0.0, 0.0, 5.0])
    dt = 1e-4
    state = step(MODEL, DATA, PlantState(Q_WORK, np.zeros(5)), _gravity(MODEL, Q_WORK), f, dt, 4)
    M, _ = dm.dynamics_terms(MODEL, DATA, Q_WORK, np.zeros(5))
    J_lin = dm.tool_kinematics(MODEL, DATA, Q_WORK, np.zeros(5)).J[:3]
    expected_dq = 0.5 * dt**2 * np.linalg.solve(M, J_lin.T @ f)
    np.testing.assert_allclose(state.q - Q_WORK, expected_dq, rtol=1e-3, atol=1e-14)
    dp = dm.tool_kinematics(MODEL, DATA, state.q, np.zeros(5)).p - dm.WORKING_TIP
    np.testing.assert_allclose(dp, J_lin @ expected_dq, rtol=1e-3, atol=1e-14)
    assert dp @ f > 0.0 and dp[2] > 0.0


def _undamped_model():
    model = dm.load_model()
    model.damping[:] = 0.0
    return model


def test_free_fall_conserves_energy_without_damping():
    model = _undamped_model()
    data = model.createData()
    state = PlantState(np.array([0.3, -0.8, 1.2, -0.5, 0.4]), np.zeros(5))
    e0 = _energy(model, data, state)
    speeds = []
    for _ in range(500):
        state = step(model, data, state, np.zeros(5), ZERO3, 1e-3, 1)
        speeds.append(np.linalg.norm(state.v))
    assert max(speeds) > 1.0  # it really fell
    assert _energy(model, data, state) == pytest.approx(e0, abs=1e-6)


def test_damping_dissipates_exactly_the_viscous_power():
    """dE/dt = −q̇ᵀ·D·q̇ with D = diag(model.damping), no input, no contact."""
    data = MODEL.createData()
    dt = 1e-3
    state = PlantState(Q_WORK.copy(), np.array([2.0, -1.0, 1.5, 3.0, -3.0]))
    energy, power = [_energy(MODEL, data, state)], [state.v @ (MODEL.damping * state.v)]
    for _ in range(300):
        state = step(MODEL, data, state, np.zeros(5), ZERO3, dt, 4)
        energy.append(_energy(MODEL, data, state))
        power.append(state.v @ (MODEL.damping * state.v))
    assert np.all(np.diff(energy) < 0.0)
    dissipated = np.trapezoid(power, dx=dt)
    assert energy[0] - energy[-1] == pytest.approx(dissipated, rel=1e-4)


def test_rk4_is_fourth_order():
    state = PlantState(Q_WORK + 0.1, np.array([1.0, -2.0, 1.5, 2.0, -1.0]))
    tau = 0.5 * _gravity(MODEL, Q_WORK)
    f = np.array([1.0, -0.5, 4.0])

    def final(n):
        return step(MODEL, DATA, state, tau, f, 0.2, n)

    ref = final(1024)
    runs = [final(n) for n in (8, 16, 32)]
    err = [np.linalg.norm(np.concatenate([r.q - ref.q, r.v - ref.v])) for r in runs]
    ratios = [err[0] / err[1], err[1] / err[2]]
    assert all(12.0 < r < 20.0 for r in ratios), ratios


def test_the_plant_gives_at_most_each_joints_effort_limit():
    from kb_tissue_sim.plant import Plant
    clipped, limited = Plant(dm.WORKING_TIP, 1e-3, 1), Plant(dm.WORKING_TIP, 1e-3, 1)
    huge = np.array([0.0, 0.0, -1e6, 0.0, 0.0, 0.0])  # N: far beyond what the motors give
    tau = np.clip(dm.joint_torque(clipped.tool.J, huge), -MODEL.effortLimit, MODEL.effortLimit)
    clipped.advance(huge, ZERO3)
    expected = step(MODEL, DATA, limited.state, tau, ZERO3, 1e-3, 1)  # the limits applied by hand
    np.testing.assert_array_equal(clipped.state.q, expected.q)
    np.testing.assert_array_equal(clipped.state.v, expected.v)
    assert clipped.saturated == 1
    nominal = np.linalg.pinv(clipped.tool.J.T) @ (0.5 * MODEL.effortLimit)  # within every limit
    before = step(MODEL, DATA, clipped.state, dm.joint_torque(clipped.tool.J, nominal), ZERO3, 1e-3, 1)
    clipped.advance(nominal, ZERO3)
    np.testing.assert_array_equal(clipped.state.q, before.q)
    assert clipped.saturated == 1
