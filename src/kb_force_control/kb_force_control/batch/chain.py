"""The D2M2 model's kinematics and dynamics terms over N runs in numpy: a serial chain of revolute
joints about their frame's x, y or z (what load_model builds), read from each run's Pinocchio model
(its own model_mass_scale). Equal to model.tool_kinematics / dynamics_terms to rounding (test).

Per body b (after joint b), world frame: placement (R_b, o_b), angular velocity ω_b = Σ_{j≤b} z_j q̇_j,
at q̈ = 0 angular acceleration α_b = Σ_{j≤b} (ω_j × z_j) q̇_j, and the velocity and classical
acceleration of its origin, propagated along the chain. A point r from o_b moves with
v = v_o + ω×r, a = a_o + α×r + ω×(ω×r). Eq. 2's terms by virtual work over the bodies' centres
of mass c: M = Σ m·Jvᵀ·Jv + Jωᵀ·I_w·Jω (+ armature), h = Σ Jvᵀ·m(a_c − g) + Jωᵀ·(I_w·α + ω×I_w·ω).
"""
from __future__ import annotations

import numpy as np

from d2m2_description.model import tool_frame_id

AXES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}


def cross(a, b):
    """a × b over the last axis (np.cross's result, without its overhead)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def is_chain(model) -> bool:
    """A serial chain of x/y/z revolute joints, one per velocity, the tool frame on the last."""
    joints = [model.joints[i].shortname() for i in range(1, model.njoints)]
    return (all(j in AXES for j in joints) and list(model.parents) == [0, *range(model.njoints - 1)]
            and model.nv == len(joints) and model.frames[tool_frame_id(model)].parentJoint == model.njoints - 1)


def _rotation(axis: int, q: np.ndarray) -> np.ndarray:
    c, s = np.cos(q), np.sin(q)
    R = np.zeros((len(q), 3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]  # the plane the joint turns
    R[:, axis, axis] = 1.0
    R[:, i, i] = R[:, j, j] = c
    R[:, j, i], R[:, i, j] = s, -s
    return R


class Chain:
    """terms(q, v) -> (M (N, n, n), h (N, n), p, R, v_lin, omega, J (N, 6, n), Jdot_qdot (N, 6))."""

    def __init__(self, models: list):
        ref = models[0]
        self.axes = [AXES[ref.joints[i].shortname()] for i in range(1, ref.njoints)]
        self.R_place = np.array([ref.jointPlacements[i].rotation for i in range(1, ref.njoints)])
        self.t_place = np.array([ref.jointPlacements[i].translation for i in range(1, ref.njoints)])
        tool = ref.frames[tool_frame_id(ref)].placement
        self.R_tool, self.t_tool = tool.rotation.copy(), tool.translation.copy()
        self.gravity = ref.gravity.linear.copy()
        bodies = range(1, ref.njoints)
        self.mass = np.array([[m.inertias[i].mass for i in bodies] for m in models])  # (N, B)
        self.lever = np.array([[m.inertias[i].lever for i in bodies] for m in models])  # (N, B, 3)
        self.inertia = np.array([[m.inertias[i].inertia for i in bodies] for m in models])  # about c, body axes
        self.armature = np.array([m.armature for m in models])
        self.below = np.tril(np.ones((len(self.axes), len(self.axes)), bool))  # [b, j]: joint j moves body b

    def keep(self, idx):
        for name in ("mass", "lever", "inertia", "armature"):
            setattr(self, name, getattr(self, name)[idx])

    def _placements(self, q):
        n, nb = q.shape
        R, o = np.empty((n, nb, 3, 3)), np.empty((n, nb, 3))
        R_prev, o_prev = np.broadcast_to(np.eye(3), (n, 3, 3)), np.zeros((n, 3))
        for b, axis in enumerate(self.axes):
            o[:, b] = o_prev + R_prev @ self.t_place[b]
            R[:, b] = R_prev @ self.R_place[b] @ _rotation(axis, q[:, b])
            R_prev, o_prev = R[:, b], o[:, b]
        return R, o

    def _motion(self, z, o, v):
        """ω, α (N, B, 3) and the origins' velocity and acceleration (N, B, 3), at q̈ = 0."""
        omega = np.cumsum(z * v[:, :, None], axis=1)
        alpha = np.cumsum(cross(omega, z) * v[:, :, None], axis=1)
        # origin b+1 is a point of body b: its velocity and acceleration add body b's at r = o_{b+1} − o_b
        r, w = o[:, 1:] - o[:, :-1], omega[:, :-1]
        v_o, a_o = np.zeros_like(o), np.zeros_like(o)
        v_o[:, 1:] = np.cumsum(cross(w, r), axis=1)
        a_o[:, 1:] = np.cumsum(cross(alpha[:, :-1], r) + cross(w, cross(w, r)), axis=1)
        return omega, alpha, v_o, a_o

    def terms(self, q, v):
        R, o = self._placements(q)
        z = np.stack([R[:, b, :, axis] for b, axis in enumerate(self.axes)], axis=1)  # (N, B, 3): axes in world
        omega, alpha, v_o, a_o = self._motion(z, o, v)
        last = len(self.axes) - 1
        p = o[:, last] + R[:, last] @ self.t_tool
        r = p - o[:, last]
        w = omega[:, last]
        v_lin = v_o[:, last] + cross(w, r)
        drift = np.concatenate((a_o[:, last] + cross(alpha[:, last], r) + cross(w, cross(w, r)), alpha[:, last]),
                               axis=1)
        J = np.concatenate((cross(z, p[:, None] - o), z), axis=2).transpose(0, 2, 1)
        M, h = self._dynamics(R, o, z, omega, alpha, v_o, a_o)
        return M, h, p, R[:, last] @ self.R_tool, v_lin, w, J, drift

    def _dynamics(self, R, o, z, omega, alpha, v_o, a_o):
        n, nb = o.shape[:2]
        r = (R @ self.lever[..., None])[..., 0]  # o_b to the centre of mass, world
        c = o + r
        a_c = a_o + cross(alpha, r) + cross(omega, cross(omega, r))
        I_w = R @ self.inertia @ R.transpose(0, 1, 3, 2)
        mask = self.below[None, :, :, None]  # (1, B, J, 1)
        Jv = np.where(mask, cross(z[:, None, :, :], c[:, :, None, :] - o[:, None, :, :]), 0.0)  # (N, B, J, 3)
        Jw = np.where(mask, z[:, None, :, :], 0.0)
        # sums over the bodies as matrix products: (N, J, 3B) @ (N, 3B, J)
        JvT, JwT = (x.transpose(0, 2, 1, 3).reshape(n, nb, 3 * nb) for x in (Jv, Jw))
        Jv_m = (Jv * self.mass[:, :, None, None]).transpose(0, 2, 1, 3).reshape(n, nb, 3 * nb)
        Jw_I = (Jw @ I_w).transpose(0, 2, 1, 3).reshape(n, nb, 3 * nb)
        M = Jv_m @ JvT.transpose(0, 2, 1) + Jw_I @ JwT.transpose(0, 2, 1)
        M[:, np.arange(nb), np.arange(nb)] += self.armature
        f = self.mass[:, :, None] * (a_c - self.gravity)
        I_alpha, I_omega = (I_w @ alpha[..., None])[..., 0], (I_w @ omega[..., None])[..., 0]
        torque = I_alpha + cross(omega, I_omega)
        h = (JvT @ f.reshape(n, 3 * nb, 1) + JwT @ torque.reshape(n, 3 * nb, 1))[..., 0]
        return M, h
