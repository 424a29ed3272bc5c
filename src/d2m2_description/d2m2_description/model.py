"""Pinocchio helpers for the D2M2 stand-in (paper eq. 2-5).

Pinocchio style: an immutable ``pin.Model`` plus a scratch ``pin.Data``; free
functions of (model, data, q, v) with no hidden state. SI units throughout.
"""
from dataclasses import dataclass
from functools import lru_cache
from importlib.resources import files
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv

URDF_PATH = str(files("d2m2_description").joinpath("urdf", "d2m2.urdf"))
TOOL_FRAME = "tool_tip"
JOINT_NAMES = ("j1", "j2", "j3", "j4", "j5")
# Task = rows of the 6xN LOCAL_WORLD_ALIGNED tool Jacobian (vx vy vz wx wy wz):
# tip linear velocity + world wx, wy, i.e. the tilt of a downward tool axis.
# wz (spin about the tool axis) is left free: the robot has only 5 joints.
TASK_ROWS = (0, 1, 2, 3, 4)
WORKING_TIP = np.array([0.40, 0.0, 0.15])  # recommended tip position [m]
TOOL_DOWN = np.array([0.0, 0.0, -1.0])  # tool +z in world at the working pose
_IK_SEED = np.array([0.0, -1.0, 1.6, -0.6, 0.0])  # elbow-up branch

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class ToolState:
    """Tool-tip kinematics, all in the world-aligned frame at the tip."""

    p: np.ndarray  # (3,) position [m]
    R: np.ndarray  # (3, 3) orientation, columns = tool axes in world
    v_lin: np.ndarray  # (3,) linear velocity [m/s]
    omega: np.ndarray  # (3,) angular velocity [rad/s]
    J: np.ndarray  # (6, nv) Jacobian, rows vx vy vz wx wy wz
    Jdot_qdot: np.ndarray  # (6,) classical acceleration drift J̇q̇


def load_model(urdf_path=URDF_PATH, mass_scale=1.0):
    """Build the Pinocchio model; mass_scale multiplies every link mass and inertia."""
    path = Path(urdf_path)
    if not path.is_file():
        raise FileNotFoundError(f"D2M2 URDF not found: {path}")
    if not mass_scale > 0.0:
        raise ValueError(f"mass_scale must be > 0, got {mass_scale}")
    model = pin.buildModelFromUrdf(str(path))
    for i, inertia in enumerate(model.inertias):
        model.inertias[i] = pin.Inertia(
            mass_scale * inertia.mass, inertia.lever, mass_scale * inertia.inertia
        )
    return model


@lru_cache(maxsize=8)
def tool_frame_id(model):
    if not model.existFrame(TOOL_FRAME):
        raise ValueError(f"model has no frame named {TOOL_FRAME!r}")
    return model.getFrameId(TOOL_FRAME)


@lru_cache(maxsize=8)
def _strictly_lower(n: int):
    return np.tril_indices(n, -1)


def dynamics_terms(model, data, q, v):
    """Eq. 2: joint-space inertia M(q) (full symmetric) and h = C(q,q̇)q̇ + g(q)."""
    M = pin.crba(model, data, q).copy()  # crba fills the upper triangle only
    lower = _strictly_lower(model.nv)
    M[lower] = M.T[lower]
    h = pin.nonLinearEffects(model, data, q, v).copy()
    return M, h


def tool_kinematics(model, data, q, v):
    fid = tool_frame_id(model)
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.computeJointJacobians(model, data)  # from the placements just computed
    pose = pin.updateFramePlacement(model, data, fid)
    twist = pin.getFrameVelocity(model, data, fid, _LWA)
    drift = pin.getFrameClassicalAcceleration(model, data, fid, _LWA)  # J̇q̇ at q̈ = 0
    return ToolState(
        p=pose.translation.copy(),
        R=pose.rotation.copy(),
        v_lin=twist.linear.copy(),
        omega=twist.angular.copy(),
        J=pin.getFrameJacobian(model, data, fid, _LWA).copy(),
        Jdot_qdot=drift.vector.copy(),
    )


def operational_space(M, h, J, Jdot_qdot, solve=None):
    """Eq. 3: Mx = (J M⁻¹ Jᵀ)⁻¹ and bias = Cx·ẋ + gx = Mx J M⁻¹ h − Mx J̇q̇.

    J (m x n, full row rank) and Jdot_qdot (m,) are the task rows. Commanding
    F = Fe + Mx·u + bias, tau = Jᵀ F gives task acceleration ẍ = u (eq. 4-5).
    Both inverses are Cholesky solves (LAPACK dposv: M and J M⁻¹ Jᵀ are symmetric positive
    definite), a quarter of numpy.linalg's per-call cost at this size; LinAlgError at a
    singular task Jacobian. N runs at once: M (N, n, n), h (N, n), J (N, m, n), Jdot_qdot (N, m)
    with solve=spd_solve_runs.
    """
    solve = solve or _spd_solve
    Minv_JT = solve(M, J.swapaxes(-1, -2), "the joint-space inertia M")
    Mx = solve(J @ Minv_JT, np.eye(J.shape[-2]), "J M⁻¹ Jᵀ (the task Jacobian is singular)")
    Mx = 0.5 * (Mx + Mx.swapaxes(-1, -2))
    bias = _matvec(Mx, _matvec(Minv_JT.swapaxes(-1, -2), h) - Jdot_qdot)
    return Mx, bias


def _matvec(A, x):
    """A·x of one run, or of each of N runs (A (N, m, n), x (N, n))."""
    return A @ x if A.ndim == 2 else (A @ x[..., None])[..., 0]


def _spd_solve(A, B, what: str):
    """A⁻¹B for symmetric positive definite A."""
    _, x, info = dposv(A, B)
    if info != 0:
        raise np.linalg.LinAlgError(f"{what} is not positive definite (LAPACK dposv info {info})")
    return x


def spd_solve_runs(A, B, what: str):
    """A⁻¹B for N symmetric positive definite A (N, n, n): numpy's Cholesky proves them so
    (LinAlgError naming `what` otherwise), numpy's solve over the runs."""
    try:
        np.linalg.cholesky(A)
    except np.linalg.LinAlgError:
        raise np.linalg.LinAlgError(f"{what} is not positive definite in a run") from None
    return np.linalg.solve(A, B)


def joint_torque(J, wrench6):
    """Joint torques tau = Jᵀ·wrench realising a wrench at the tool tip."""
    return J.T @ wrench6


def forward_dynamics(model, data, q, v, tau):
    """q̈ from eq. 2 with viscous joint friction tau_f = −damping·q̇."""
    return pin.aba(model, data, q, v, tau - model.damping * v).copy()


def _ik_residual(tool, p_tip):
    """Stacked 6-D error and Jacobian: tip position and tool axis vs. TOOL_DOWN."""
    z = tool.R[:, 2]
    J_axis = -pin.skew(z) @ tool.J[3:]  # dz/dq = ω × z
    err = np.concatenate([p_tip - tool.p, TOOL_DOWN - z])
    return err, np.vstack([tool.J[:3], J_axis])


def working_pose(model, data, p_tip, q0=_IK_SEED, tol=1e-10, max_iter=300, damping=1e-4):
    """Damped least-squares IK: tool tip at p_tip [m], tool axis pointing down (world −z)."""
    p_tip = np.asarray(p_tip, dtype=float)
    q = np.array(q0, dtype=float)
    zero_v = np.zeros(model.nv)
    for _ in range(max_iter):
        err, J = _ik_residual(tool_kinematics(model, data, q, zero_v), p_tip)
        if np.linalg.norm(err) < tol:
            return _check_limits(model, q, p_tip)
        dq = np.linalg.solve(J.T @ J + damping**2 * np.eye(model.nv), J.T @ err)
        q = q + dq * min(1.0, 0.3 / np.linalg.norm(dq))  # cap the step at 0.3 rad
    raise ValueError(
        f"working_pose: IK did not converge for tip {p_tip.tolist()} m with the tool "
        f"pointing down (residual {np.linalg.norm(err):.3g} after {max_iter} iterations); "
        "the point is probably out of reach"
    )


def _check_limits(model, q, p_tip):
    if np.any(q < model.lowerPositionLimit) or np.any(q > model.upperPositionLimit):
        raise ValueError(
            f"working_pose: solution for tip {p_tip.tolist()} m violates joint limits: q = {q}"
        )
    return q
