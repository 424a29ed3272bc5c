"""robot_guard.RobotGuard over runs: its kernels (clip_norm, tool_speed, predict_force) on the runs'
stacked limits and force-rate states; each run's own RobotGuard keeps its latch, its reason and,
once stopped, computes its stop command."""
from __future__ import annotations

import numpy as np

from d2m2_description.model import tool_kinematics
from kb_common import runs
from kb_tissue_sim.dynamics import PlantState
from kb_tissue_sim.robot_guard import clip_norm, force_reason, predict_force, speed_reason, tool_speed


class GuardBatch(runs.Runs):
    def __init__(self, guards: list):
        self.guards = list(guards)  # each run's RobotGuard
        self.limits = runs.stack([g.limits for g in guards])
        self.rate = runs.stack([g.rate for g in guards])

    @property
    def stopped(self) -> np.ndarray:
        return np.array([g.stopped for g in self.guards], bool)

    def command(self, wrench, f_contact, t: float, model, data, q, v, tool) -> np.ndarray:
        """RobotGuard.command for every run: wrench (N,6), f_contact (N,3), the plant's q, v, ToolBatch."""
        f_e = f_contact[:, 2]
        self._check(t, f_e, tool)
        wrench = np.concatenate((clip_norm(wrench[:, :3].T, self.limits.max_force)[0],
                                 clip_norm(wrench[:, 3:].T, self.limits.max_torque)[0])).T
        for i in np.flatnonzero(self.stopped):  # the guard's own command, on the robot's model (Pinocchio)
            wrench[i] = self.guards[i].stop_wrench(float(f_e[i]), model, data, PlantState(q[i], v[i]),
                                                   tool_kinematics(model, data, q[i], v[i]))
        return wrench

    def _check(self, t: float, f_e: np.ndarray, tool):
        """RobotGuard._check: the tool's speed, then the force predicted `horizon` ahead."""
        speed = tool_speed(tool.v_lin.T)
        for i in np.flatnonzero(speed > self.limits.max_speed):
            self.guards[i].trip(t, speed_reason(float(speed[i]), self.guards[i].limits))
        rate, rising, predicted = predict_force(self.limits, self.rate, t, f_e)
        self.rate = rate._replace(last_t=np.full(len(f_e), t), last_f=np.array(f_e), rates=np.array(rate.rates))
        for i in np.flatnonzero(predicted > self.limits.contact_force_limit):
            self.guards[i].trip(t, force_reason(float(f_e[i]), float(rising[i]), float(predicted[i]),
                                                self.guards[i].limits))
