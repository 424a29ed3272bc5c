"""plant.Plant over runs (eq. 2): RK4 in numpy over N, the tool kinematics and forward dynamics of
d2m2_description.batch, the robot guard of guard.py, each run's command delay a tap of one delay
line (the commands of the block's largest delay's periods, (N, D + 1, 6))."""
from __future__ import annotations

import numpy as np

from d2m2_description.batch import Chain, Dynamics
from kb_common import runs
from kb_tissue_sim import config
from kb_tissue_sim.batch.guard import GuardBatch
from kb_tissue_sim.dynamics import rk4


class PlantBatch(runs.Runs):
    """advance(wrench (N,6), f_contact (N,3)), as Plant.advance for each run; q, v (N,5), tool (ToolBatch).

    Built from the runs' own Plant objects (their initial pose, guard, command delay and settings:
    one model, period and substeps for the block)."""

    def __init__(self, plants: list):
        first = plants[0]
        self.model, self.data = first.model, first.data  # the guard's stop command (runs it per run)
        self.chain, self.dynamics = Chain(first.model), Dynamics(first.model)
        self.period, self.substeps, self.periods = first.period, first.substeps, first.periods
        self.q = np.array([p.state.q for p in plants])
        self.v = np.array([p.state.v for p in plants])
        self.guard = GuardBatch([p.guard for p in plants])
        self.delay = np.array([p.command_delay for p in plants], int)  # periods, each run's tap
        self.sent = np.zeros((len(plants), self.delay.max(initial=0) + 1, 6))  # ring: the last D + 1 commands
        self.tool = self.chain.tool_kinematics(self.q, self.v, drift=False)

    @property
    def tool_p(self):
        return self.tool.p

    @property
    def tool_v(self):
        return self.tool.v_lin

    def guard_stops(self) -> list:
        return [g.summary() if g.stopped else "" for g in self.guard.guards]

    @property
    def guard_stopped(self) -> np.ndarray:
        """Each run's robot guard: latched (bool, N)."""
        return np.array([g.stopped for g in self.guard.guards], bool)

    def advance(self, wrench: np.ndarray, f_contact: np.ndarray):
        depth = self.sent.shape[1]
        if depth > 1:  # as Plant's queue: the command sent `delay` periods ago (zeros before)
            self.sent[:, self.periods % depth] = wrench
            wrench = self.sent[np.arange(len(self.delay)), (self.periods - self.delay) % depth]
        wrench = self.guard.command(wrench, f_contact, self.periods * self.period, self.model, self.data, self.q,
                                    self.v, self.tool)
        self.periods += 1
        tau = np.einsum("nji,nj->ni", self.tool.J, wrench)  # model.joint_torque: τ = Jᵀ·Fa
        limit = self.model.effortLimit
        tau = np.minimum(np.maximum(tau, -limit), limit)  # the amplifiers' effort limits
        self._step(tau, np.asarray(f_contact, float))
        self.tool = self.chain.tool_kinematics(self.q, self.v, drift=False)

    def _step(self, tau, f):
        def qddot(q, v):
            return self.dynamics.forward(q, v, tau + np.einsum("nji,nj->ni", self.chain.linear_jacobian(q), f))
        self.q, self.v = rk4(qddot, self.q, self.v, self.period, self.substeps)


def make_plant_batch(vs: list) -> PlantBatch:
    """The d2m2_plant dicts of N runs, of one substeps and control_rate."""
    return PlantBatch([config.make_plant(v) for v in vs])
