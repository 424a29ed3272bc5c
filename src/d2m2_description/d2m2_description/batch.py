"""The tool kinematics and the forward dynamics of model.py over a leading run axis N.

Kinematics: the D2M2's chain (revolute joints about their own x, y or z axis, each after a fixed
placement) composed in numpy over the runs; ten numpy operations per joint whatever N, where
model.tool_kinematics makes six Pinocchio calls per run (Pinocchio 4.1 has no batched kinematics).
Forward dynamics: Pinocchio's abaInParallel over a ModelPool, one call for the N runs; M and h:
model.dynamics_terms run by run (docs/results/performance.md: the costs). The kinematics give
model.py's values to rounding (the operations are the same up to their order), tested.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from d2m2_description.model import dynamics_terms, tool_frame_id

_AXES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}


@dataclass(frozen=True)
class ToolBatch:
    """model.ToolState over runs: p (N,3), R (N,3,3), v_lin (N,3), omega (N,3), J (N,6,nv), Jdot_qdot (N,6)."""
    RUN_AXIS = 0  # the runs are its rows (kb_common.runs.take)
    p: np.ndarray
    R: np.ndarray
    v_lin: np.ndarray
    omega: np.ndarray
    J: np.ndarray
    Jdot_qdot: np.ndarray | None  # None where not asked for (tool_kinematics(drift=False))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b over the last axis (3): np.cross's own axis handling costs more than the products here."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def _turned(R: np.ndarray, axis: int, angle: np.ndarray) -> np.ndarray:
    """R (N,3,3) times the rotation by angle (N,) rad about the local axis 0, 1 or 2: two columns
    mix (a 3x3 product per run would cost more than all the rest)."""
    i, j = (axis + 1) % 3, (axis + 2) % 3  # cyclic: the rotation's [j, i] is +sin for every axis
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    out = R.copy()
    out[:, :, i] = c * R[:, :, i] + s * R[:, :, j]
    out[:, :, j] = c * R[:, :, j] - s * R[:, :, i]
    return out


class Chain:
    """The model's serial chain of single-axis revolute joints and its tool frame, in numpy."""

    def __init__(self, model):
        self.nv = model.nv
        self.axes, self.placements = [], []
        for i in range(1, model.njoints):
            name = model.joints[i].shortname()
            if name not in _AXES or model.parents[i] != i - 1:
                raise ValueError(f"batched kinematics: joint {i} is a {name} of parent {model.parents[i]}; "
                                 "only a serial chain of revolute X, Y or Z joints is supported")
            self.axes.append(_AXES[name])
            M = model.jointPlacements[i]
            self.placements.append((None if np.array_equal(M.rotation, np.eye(3)) else M.rotation.copy(),
                                    M.translation.copy()))
        frame = model.frames[tool_frame_id(model)]
        self.tool = (frame.placement.rotation.copy(), frame.placement.translation.copy())

    def joints(self, q: np.ndarray, bodies: list | None = None):
        """Each joint's world axis and origin, (nv, N, 3) each, and the tool's R (N,3,3), p (N,3);
        each link's rotation (N,3,3) appended to `bodies` if given."""
        n = q.shape[0]
        R, p = np.broadcast_to(np.eye(3), (n, 3, 3)), np.zeros((n, 3))
        axes, origins = [], []
        for k, (axis, (R_fixed, p_fixed)) in enumerate(zip(self.axes, self.placements)):
            p = p + R @ p_fixed
            R = _turned(R if R_fixed is None else R @ R_fixed, axis, q[:, k])
            axes.append(R[:, :, axis])
            origins.append(p)
            if bodies is not None:
                bodies.append(R)
        R_tool, p_tool = self.tool
        return np.array(axes), np.array(origins), R @ R_tool, p + R @ p_tool

    def jacobian(self, axes, origins, p_tool) -> np.ndarray:
        """(N, 6, nv) LOCAL_WORLD_ALIGNED Jacobian of the tool point: (z_i × (p − p_i); z_i) per joint."""
        J = np.empty((p_tool.shape[0], 6, self.nv))
        J[:, :3] = _cross(axes, p_tool - origins).transpose(1, 2, 0)
        J[:, 3:] = axes.transpose(1, 2, 0)
        return J

    def linear_jacobian(self, q: np.ndarray) -> np.ndarray:
        """(N, 3, nv): the tool point's linear rows of the Jacobian at q (N, nv)."""
        axes, origins, _, p = self.joints(q)
        return _cross(axes, p - origins).transpose(1, 2, 0)

    def tool_kinematics(self, q: np.ndarray, v: np.ndarray, drift: bool = True) -> ToolBatch:
        """model.tool_kinematics for each run: q, v (N, nv); drift False: without J̇q̇ (a fifth of the cost)."""
        axes, origins, R, p = self.joints(q)
        J = self.jacobian(axes, origins, p)
        twist = np.einsum("nij,nj->ni", J, v)
        return ToolBatch(p, R, twist[:, :3], twist[:, 3:], J,
                         self._drift(axes, origins, p, twist[:, :3], v) if drift else None)

    def _drift(self, axes, origins, p_tool, v_tool, v) -> np.ndarray:
        """J̇q̇ at q̈ = 0 (classical acceleration): Σ_i q̇_i·((ω_i × z_i) × (p − p_i) + z_i × (ṗ − ṗ_i) ; ω_i × z_i),
        with ω_i = Σ_{j≤i} z_j q̇_j the angular velocity of link i and ṗ_i the velocity of joint i's origin."""
        rates = axes * v.T[:, :, None]  # z_i q̇_i, (nv, N, 3)
        omega = np.cumsum(rates, axis=0)
        drift = np.zeros((v.shape[0], 6))
        v_origin = np.zeros_like(v_tool)
        for i in range(self.nv):
            if i:
                v_origin = v_origin + _cross(omega[i - 1], origins[i] - origins[i - 1])
            z_dot = _cross(omega[i], axes[i])
            drift[:, :3] += v[:, i, None] * (_cross(z_dot, p_tool - origins[i]) + _cross(axes[i], v_tool - v_origin))
            drift[:, 3:] += v[:, i, None] * z_dot
        return drift


class Dynamics:
    """Eq. 2's terms over runs: q̈ through Pinocchio's abaInParallel (one call for the N runs, on a
    ModelPool; one thread: a study's workers are the cores' processes), M and h through
    model.dynamics_terms run by run (Pinocchio 4.1 has no batched crba: its crba and
    nonLinearEffects cost about 2 µs a run, less than a numpy composite-rigid-body pass over the
    runs). scale: each run's mass_scale (load_model's): M and h are linear in
    the masses and inertias."""

    def __init__(self, model):
        self.model, self.data = model, model.createData()
        self.pool = pin.ModelPool(model, 1)
        self.damping = model.damping.copy()
        self.chain = Chain(model)

    def forward(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ (N, nv) of eq. 2 with viscous friction −damping·q̇, for q, v, tau (N, nv)."""
        qc, vc = np.ascontiguousarray(q.T), np.ascontiguousarray(v.T)
        a = np.empty_like(vc)
        pin.abaInParallel(1, self.pool, qc, vc, np.ascontiguousarray((tau - self.damping * v).T), a)
        return a.T

    def terms(self, q: np.ndarray, v: np.ndarray, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """model.dynamics_terms for each run: M (N, nv, nv) and h = C(q,q̇)q̇ + g(q) (N, nv)."""
        M, h = zip(*(dynamics_terms(self.model, self.data, qi, vi) for qi, vi in zip(q, v)))
        return scale[:, None, None] * np.array(M), scale[:, None] * np.array(h)
