"""The controller's model terms over N runs (each run's own model: its model_mass_scale): the
chain's kinematics and eq. 2's terms, and eq. 3's operational space as numpy stacks (N, 5, 5)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from d2m2_description.model import TASK_ROWS, dynamics_terms, operational_space, tool_kinematics
from kb_force_control.batch.chain import Chain, is_chain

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


class ModelTerms:
    """terms(q, v) -> BatchTool of the runs' models: batch.chain's numpy over the runs for the
    D2M2 chain, else (another model) Pinocchio run by run."""

    def __init__(self, models: list):
        self.models = models
        self.datas = [model.createData() for model in models]
        self.chain = Chain(models) if all(is_chain(model) for model in models) else None

    def keep(self, idx):
        self.models, self.datas = [self.models[i] for i in idx], [self.datas[i] for i in idx]
        if self.chain is not None:
            self.chain.keep(idx)

    def terms(self, q: np.ndarray, v: np.ndarray) -> BatchTool:
        if self.chain is not None:
            M, h, p, R, v_lin, omega, J, drift = self.chain.terms(q, v)
        else:
            M, h, p, R, v_lin, omega, J, drift = self._per_run(q, v)
        return BatchTool(p, R, v_lin, omega, *operational_space_batch(M, h, J[:, ROWS], drift[:, ROWS]))

    def _per_run(self, q, v):
        n = len(self.models)
        M, h = np.empty((n, 5, 5)), np.empty((n, 5))
        p, R, v_lin, omega = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3))
        J, drift = np.empty((n, 6, 5)), np.empty((n, 6))
        for i, (model, data) in enumerate(zip(self.models, self.datas)):
            M[i], h[i] = dynamics_terms(model, data, q[i], v[i])
            tool = tool_kinematics(model, data, q[i], v[i])
            p[i], R[i], v_lin[i], omega[i], J[i], drift[i] = tool.p, tool.R, tool.v_lin, tool.omega, tool.J, tool.Jdot_qdot
        return M, h, p, R, v_lin, omega, J, drift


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
