"""robot_guard.RobotGuard over runs: the per-period checks and wrench limits in numpy; each run's
own RobotGuard keeps its latch, its reason and, once stopped, computes its stop command."""
from __future__ import annotations

import numpy as np

from d2m2_description.model import tool_kinematics
from kb_tissue_sim.dynamics import PlantState
from kb_tissue_sim.robot_guard import RATE_PERIODS, force_rate, force_reason, speed_reason, sustained_rate


def _norm(x: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("ni,ni->n", x, x))


def _clip_norm(x: np.ndarray, limit: np.ndarray) -> np.ndarray:
    norm = _norm(x)
    over = norm > limit
    return np.where(over[:, None], x * (limit / np.where(over, norm, 1.0))[:, None], x)


class GuardBatch:
    def __init__(self, guards: list):
        self.guards = list(guards)  # each run's RobotGuard
        self._limits()
        self._last_t = np.full(len(guards), np.nan)  # s: the previous period (nan: none yet)
        self._last_f = np.zeros(len(guards))  # N
        self._rates = np.zeros((RATE_PERIODS - 1, len(guards)))  # N/s, the force rates of the periods before this one

    def _limits(self):
        for name in ("max_force", "max_torque", "contact_force_limit", "horizon", "max_speed"):
            setattr(self, name, np.array([getattr(g.limits, name) for g in self.guards]))

    def keep(self, idx):
        self.guards = [self.guards[i] for i in idx]
        self._limits()
        self._last_t, self._last_f, self._rates = self._last_t[idx], self._last_f[idx], self._rates[:, idx]

    @property
    def stopped(self) -> np.ndarray:
        return np.array([g.stopped for g in self.guards], bool)

    def command(self, wrench, f_contact, t: float, model, data, q, v, tool) -> np.ndarray:
        """RobotGuard.command for every run: wrench (N,6), f_contact (N,3), the plant's q, v, ToolBatch."""
        f_e = f_contact[:, 2]
        self._check(t, f_e, tool)
        wrench = np.concatenate((_clip_norm(wrench[:, :3], self.max_force), _clip_norm(wrench[:, 3:], self.max_torque)),
                                axis=1)
        for i in np.flatnonzero(self.stopped):  # the guard's own command, on the robot's model (Pinocchio)
            wrench[i] = self.guards[i].stop_wrench(float(f_e[i]), model, data, PlantState(q[i], v[i]),
                                                   tool_kinematics(model, data, q[i], v[i]))
        return wrench

    def _check(self, t: float, f_e: np.ndarray, tool):
        """RobotGuard._check: the tool's speed, then the force predicted `horizon` ahead."""
        speed = _norm(tool.v_lin)
        for i in np.flatnonzero(speed > self.max_speed):
            self.guards[i].trip(t, speed_reason(float(speed[i]), self.guards[i].limits))
        rate = force_rate(t, f_e, self._last_t, self._last_f)
        self._last_t[:], self._last_f[:] = t, f_e
        rising = sustained_rate((rate, *self._rates))
        self._rates = np.vstack((rate, self._rates[:-1]))
        predicted = f_e + self.horizon * rising
        for i in np.flatnonzero(predicted > self.contact_force_limit):
            self.guards[i].trip(t, force_reason(float(f_e[i]), float(rising[i]), float(predicted[i]),
                                                self.guards[i].limits))
