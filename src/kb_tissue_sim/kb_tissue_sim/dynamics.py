"""D2M2 plant integrator (paper eq. 2), fixed-step RK4, no ROS.

    M(q)q̈ + C(q,q̇)q̇ + g(q) = tau_cmd + J_lin(q)ᵀ f_contact − damping·q̇

f_contact is the force the tissue applies ON the tool tip (world frame); it is
the paper's −Fe (eq. 2 writes −Jᵀ Fe with Fe the force the robot applies on
the tissue). tau_cmd and f_contact are held over dt (zero-order hold); J_lin(q)
is re-evaluated at each RK4 stage. All joints are revolute, so q lives in Rⁿ.
"""
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from d2m2_description.model import tool_frame_id

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class PlantState:
    q: np.ndarray  # joint positions [rad]
    v: np.ndarray  # joint velocities [rad/s]


def _qddot(model, data, fid, q, v, tau_cmd, f_contact, damping):
    J_lin = pin.computeFrameJacobian(model, data, q, fid, _LWA)[:3]
    tau = tau_cmd + J_lin.T @ f_contact - damping * v
    return pin.aba(model, data, q, v, tau).copy()


def step(model, data, state, tau_cmd, f_contact_world, dt, substeps=1):
    """Advance the plant by dt [s] with `substeps` RK4 substeps; returns a new PlantState."""
    fid = tool_frame_id(model)
    tau = np.asarray(tau_cmd, dtype=float)
    f = np.asarray(f_contact_world, dtype=float)
    q, v = rk4(lambda q, v: _qddot(model, data, fid, q, v, tau, f, model.damping), state.q, state.v, dt, substeps)
    return PlantState(q=q, v=v)


def rk4(qddot, q, v, dt, substeps):
    """(q, v) after dt [s] of `substeps` RK4 steps of q̈ = qddot(q, v); elementwise, so q and v may
    be one run's (nv,) or a block's (N, nv) (kb_tissue_sim.batch.plant)."""
    h = dt / substeps
    q, v = q.copy(), v.copy()
    for _ in range(substeps):
        a1 = qddot(q, v)
        v2 = v + 0.5 * h * a1
        a2 = qddot(q + 0.5 * h * v, v2)
        v3 = v + 0.5 * h * a2
        a3 = qddot(q + 0.5 * h * v2, v3)
        v4 = v + h * a3
        a4 = qddot(q + h * v3, v4)
        q += (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v += (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return q, v
