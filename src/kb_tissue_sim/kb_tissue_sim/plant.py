"""The simulated D2M2: Pinocchio model, joint state, one control period at a time (eq. 2)."""
from __future__ import annotations

from collections import deque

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
    it is clipped, and `saturated` counts the periods that were. With `command_delay` d (whole
    periods) the wrench applied in period t is the command of period t − d, zero before
    (actuation delay: transport, amplifier), turned into torques with the Jacobian of period t.
    Then the robot's own guard (robot_guard.py: wrench limit, contact force limit), if given,
    limits the command that arrives.
    """

    def __init__(self, initial_tip_position, period: float, substeps: int, model=None, guard=None,
                 command_delay: int = 0):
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
        self.command_delay = command_delay  # periods
        self._delayed = deque(np.zeros(6) for _ in range(command_delay))  # the commands still in transit

    def advance(self, wrench: np.ndarray, f_contact: np.ndarray):
        """One control period with command wrench (6,) and the tissue's force on the tool (3,)."""
        if self._delayed:
            self._delayed.append(wrench)
            wrench = self._delayed.popleft()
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
