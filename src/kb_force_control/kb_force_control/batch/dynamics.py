"""The controller's model terms over N runs: d2m2_description.batch's kinematics and M, h (each
run's model_mass_scale scaling them), eq. 3's operational space as numpy stacks (N, 5, 5)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from d2m2_description.batch import Dynamics
from d2m2_description.model import TASK_ROWS, operational_space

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


def tool_terms(dynamics: Dynamics, scale: np.ndarray, q: np.ndarray, v: np.ndarray) -> BatchTool:
    """The tool and eq. 3's terms of each run's model (dynamics: d2m2_description.batch over the
    unscaled model; scale: each run's model_mass_scale)."""
    M, h = dynamics.terms(q, v, scale)
    tool = dynamics.chain.tool_kinematics(q, v)
    Mx, bias = operational_space_batch(M, h, tool.J[:, ROWS], tool.Jdot_qdot[:, ROWS])
    return BatchTool(tool.p, tool.R, tool.v_lin, tool.omega, Mx, bias)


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
