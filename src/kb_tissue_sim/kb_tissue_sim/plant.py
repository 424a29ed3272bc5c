"""The simulated D2M2: Pinocchio model, joint state, one control period at a time (eq. 2)."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from d2m2_description.model import joint_torque, load_model, tool_kinematics, working_pose
from kb_tissue_sim.dynamics import PlantState, step


class Plant:
    """Integrates M q̈ + C q̇ + g = Jᵀ·Fa + J_linᵀ·f_contact − D q̇ over one period per `advance`.

    The command wrench Fa (force and torque at the tool tip, world axes) becomes motor torques
    τ = Jᵀ(q)·Fa at the start of the period and is held (zero-order hold, as a torque-controlled
    robot does); the contact force is held too. `substeps` RK4 steps per period. Like a motor
    amplifier, the plant gives at most each joint's effort limit (the URDF's): a torque beyond
    it is clipped, and `saturated` counts the periods that were. Before that the robot's own
    guard (robot_guard.py: wrench limit, contact force limit), if given, limits the command.
    """

    def __init__(self, initial_tip_position, period: float, substeps: int, model=None, guard=None):
        self.model = model if model is not None else load_model()
        self.data = self.model.createData()
        self.period = period
        self.substeps = substeps
        q0 = working_pose(self.model, self.data, np.asarray(initial_tip_position, float))
        self.state = PlantState(q=q0, v=np.zeros(self.model.nv))
        self.tool = tool_kinematics(self.model, self.data, self.state.q, self.state.v)
        self.saturated = 0  # periods with a torque clipped at its effort limit
        self.guard = guard
        self.periods = 0  # periods advanced: the sim time of the next is periods·period

    def advance(self, wrench: np.ndarray, f_contact: np.ndarray):
        """One control period with command wrench (6,) and the tissue's force on the tool (3,)."""
        if self.guard is not None:
            wrench = self.guard.command(wrench, f_contact, self.periods * self.period, self.model, self.data,
                                        self.state, self.tool)
        self.periods += 1
        tau = joint_torque(self.tool.J, wrench)
        limit = self.model.effortLimit
        if (np.abs(tau) > limit).any():
            self.saturated += 1
            tau = np.clip(tau, -limit, limit)
        self.state = step(self.model, self.data, self.state, tau, f_contact, self.period, self.substeps)
        self.tool = tool_kinematics(self.model, self.data, self.state.q, self.state.v)


def tool_quaternion_xyzw(R: np.ndarray) -> np.ndarray:
    """Rotation matrix -> quaternion (x, y, z, w), as geometry_msgs/Quaternion orders it."""
    return pin.Quaternion(R).coeffs()
