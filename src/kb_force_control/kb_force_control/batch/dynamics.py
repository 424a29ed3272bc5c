"""The controller's model terms over N runs: Pinocchio per run (each run's own model: its
model_mass_scale), eq. 3's operational space as numpy stacks (N, 5, 5)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from d2m2_description.model import TASK_ROWS, dynamics_terms, operational_space, tool_kinematics

ROWS = np.array(TASK_ROWS)


@dataclass(frozen=True)
class BatchTool:
    """model.ToolState over N runs, with eq. 3's task-space inertia and bias."""
    p: np.ndarray  # (N, 3) m
    R: np.ndarray  # (N, 3, 3)
    v_lin: np.ndarray  # (N, 3) m/s
    omega: np.ndarray  # (N, 3) rad/s
    Mx: np.ndarray  # (N, 5, 5)
    bias: np.ndarray  # (N, 5)


def tool_terms(models: list, datas: list, q: np.ndarray, v: np.ndarray) -> BatchTool:
    n = len(models)
    M, h = np.empty((n, 5, 5)), np.empty((n, 5))
    p, R, v_lin, omega = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3))
    J, drift = np.empty((n, len(ROWS), 5)), np.empty((n, len(ROWS)))
    for i, (model, data) in enumerate(zip(models, datas)):
        M[i], h[i] = dynamics_terms(model, data, q[i], v[i])
        tool = tool_kinematics(model, data, q[i], v[i])
        p[i], R[i], v_lin[i], omega[i] = tool.p, tool.R, tool.v_lin, tool.omega
        J[i], drift[i] = tool.J[ROWS], tool.Jdot_qdot[ROWS]
    Mx, bias = operational_space_batch(M, h, J, drift)
    return BatchTool(p, R, v_lin, omega, Mx, bias)


def operational_space_batch(M, h, J, Jdot_qdot):
    """model.operational_space over N runs: Mx = (J M⁻¹ Jᵀ)⁻¹, bias = Mx (J M⁻¹ h − J̇q̇). Cholesky
    factors prove both matrices positive definite; if one is not, the runs go one by one through
    the single function, which raises its own LinAlgError for that run."""
    try:
        np.linalg.cholesky(M)
        Minv_JT = np.linalg.solve(M, J.transpose(0, 2, 1))
        A = J @ Minv_JT
        np.linalg.cholesky(A)
    except np.linalg.LinAlgError:
        for args in zip(M, h, J, Jdot_qdot):
            operational_space(*args)
        raise
    Mx = np.linalg.inv(A)
    Mx = 0.5 * (Mx + Mx.transpose(0, 2, 1))
    bias = np.einsum("nij,nj->ni", Mx, np.einsum("nji,nj->ni", Minv_JT, h) - Jdot_qdot)
    return Mx, bias
