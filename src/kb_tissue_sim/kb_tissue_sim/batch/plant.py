"""plant.Plant over runs (eq. 2): RK4 in numpy over N, the tool kinematics and forward dynamics of
d2m2_description.batch, the robot guard of guard.py, the command delay as a queue of (N, 6)."""
from __future__ import annotations

from collections import deque

import numpy as np

from d2m2_description.batch import Chain, Dynamics
from kb_tissue_sim import config
from kb_tissue_sim.batch.guard import GuardBatch
from kb_tissue_sim.dynamics import rk4


class PlantBatch:
    """advance(wrench (N,6), f_contact (N,3)), as Plant.advance for each run; q, v (N,5), tool (ToolBatch).

    Built from the runs' own Plant objects (their initial pose, guard and settings: one model,
    period, substeps and command delay for the block)."""

    def __init__(self, plants: list):
        first = plants[0]
        self.model, self.data = first.model, first.data  # the guard's stop command (runs it per run)
        self.chain, self.dynamics = Chain(first.model), Dynamics(first.model)
        self.period, self.substeps, self.periods = first.period, first.substeps, first.periods
        self.q = np.array([p.state.q for p in plants])
        self.v = np.array([p.state.v for p in plants])
        self.guard = GuardBatch([p.guard for p in plants])
        self.limit = first.model.effortLimit.copy()
        self._delayed = deque(np.zeros((len(plants), 6)) for _ in range(first.command_delay))
        self.tool = self.chain.tool_kinematics(self.q, self.v, drift=False)

    def keep(self, idx):
        idx = np.asarray(idx, int)
        self.q, self.v = self.q[idx], self.v[idx]
        self.guard.keep(idx)
        self._delayed = deque(w[idx] for w in self._delayed)
        self.tool = self.tool.take(idx)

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
        if self._delayed:
            self._delayed.append(wrench)
            wrench = self._delayed.popleft()
        wrench = self.guard.command(wrench, f_contact, self.periods * self.period, self.model, self.data, self.q,
                                    self.v, self.tool)
        self.periods += 1
        tau = np.einsum("nji,nj->ni", self.tool.J, wrench)  # τ = Jᵀ·Fa
        tau = np.minimum(np.maximum(tau, -self.limit), self.limit)  # the amplifiers' effort limits
        self._step(tau, np.asarray(f_contact, float))
        self.tool = self.chain.tool_kinematics(self.q, self.v, drift=False)

    def _step(self, tau, f):
        def qddot(q, v):
            return self.dynamics.forward(q, v, tau + np.einsum("nji,nj->ni", self.chain.linear_jacobian(q), f))
        self.q, self.v = rk4(qddot, self.q, self.v, self.period, self.substeps)


def make_plant_batch(vs: list) -> PlantBatch:
    """The d2m2_plant dicts of N runs, of one structure (substeps, command_delay, control_rate)."""
    return PlantBatch([config.make_plant(v) for v in vs])
