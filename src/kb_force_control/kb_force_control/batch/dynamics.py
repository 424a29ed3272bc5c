"""The controller's model terms over N runs: d2m2_description.batch's kinematics and M, h (each
run's model_mass_scale scaling them), eq. 3's operational space (model.operational_space over
the runs)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from d2m2_description.batch import Dynamics
from d2m2_description.model import TASK_ROWS, operational_space, spd_solve_runs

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
    unscaled model; scale: each run's model_mass_scale). If a run's matrices are not positive
    definite, the runs go one by one through the single function, which raises its own
    LinAlgError for that run."""
    M, h = dynamics.terms(q, v, scale)
    tool = dynamics.chain.tool_kinematics(q, v)
    J, drift = tool.J[:, ROWS], tool.Jdot_qdot[:, ROWS]
    try:
        Mx, bias = operational_space(M, h, J, drift, spd_solve_runs)
    except np.linalg.LinAlgError:
        for args in zip(M, h, J, drift):
            operational_space(*args)
        raise
    return BatchTool(tool.p, tool.R, tool.v_lin, tool.omega, Mx, bias)
