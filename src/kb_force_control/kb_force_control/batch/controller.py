"""make_controller_batch: cartesian.CartesianController over N runs (force law, safety supervisor,
oscillation guard), update(t, Measurement of N rows, period) -> Command of N rows.

The single controller's period, over masks, through its kernels: the force limit; the law for
the runs still tracking (the others' law state untouched); the task acceleration (tracking, or
the safe stop's retract / hold) and its saturations; the guard on the tracking runs' u (soften,
or stop from the next period); a non-finite wrench latches the safe stop and that run's command
is made again in it.
"""
from __future__ import annotations

import numpy as np

from d2m2_description.batch import Dynamics
from d2m2_description.model import load_model
from kb_common import runs
from kb_force_control import config
from kb_force_control.batch.dynamics import BatchTool, tool_terms
from kb_force_control.batch.laws import make_law_batch
from kb_force_control.batch.safety import SafetyBatch
from kb_force_control.cartesian import NON_FINITE, Command, Measurement, force_inputs, task_acceleration, task_wrench
from kb_force_control.oscillation_guard import GuardState, observe_step, stop_reason


class ControllerBatch(runs.Runs):
    def __init__(self, vs: list):
        self.dynamics = Dynamics(load_model())  # the runs' models are this one, mass-scaled
        self.scale = np.array([v["model_mass_scale"] for v in vs], float)
        self.law = make_law_batch(vs)
        self.gains = runs.stack([config.tracking_gains(v) for v in vs])
        self.safety = SafetyBatch([config.safety_limits(v) for v in vs])
        self.guard_settings = runs.stack([config.guard_settings(v) for v in vs])
        self.guard = runs.stack([GuardState()] * len(vs))

    @property
    def stopped(self) -> np.ndarray:
        return self.safety.stopped

    @property
    def stop_time(self) -> np.ndarray:
        return self.safety.stop_time

    @property
    def stop_reason(self) -> list:
        return self.safety.reason

    def update(self, t: float, m: Measurement, period: float) -> Command:
        tool = runs.runs_last(tool_terms(self.dynamics, self.scale, m.q, m.v))
        m = runs.runs_last(m)  # the kernels' layout: (3, N)
        self.safety.check_force(t, m.force[2])
        tracking = ~self.safety.stopped
        with np.errstate(all="ignore"):
            u_force, theta = self.law.update(force_inputs(tool, m), period, tracking)
            guard, soften, stop = observe_step(self.guard_settings, self.guard, t, u_force, period)
        wrench, u_task = self._command(tool, m, tracking, u_force)
        theta = np.where(tracking[:, None], theta, self.law.theta_hat)
        self.guard = g = runs.where(tracking, guard, self.guard)
        self.law.soften(soften & tracking, self.guard_settings.factor)
        threshold = self.guard_settings.threshold
        self.safety.trigger(t, stop & tracking, lambda i: stop_reason(g.energy[i], threshold[i], g.steps_taken[i]))
        bad = ~np.isfinite(wrench).all(axis=1)  # wrench (N, 6)
        if bad.any():  # never send it: stop safely instead, this period
            self.safety.trigger(t, bad, NON_FINITE)
            again, u_again = self._command(tool, m, np.zeros_like(bad), u_force)
            wrench, u_task = np.where(bad[:, None], again, wrench), np.where(bad[:, None], u_again, u_task)
            theta = np.where(bad[:, None], self.law.theta_hat, theta)
        return Command(wrench=wrench, u_task=u_task, theta_hat=theta)

    def _command(self, tool: BatchTool, m: Measurement, tracking: np.ndarray, u_force: np.ndarray):
        """(wrench (N, 6), u_task (N, 5)): tracking runs' from the law's u, the others' the safe stop's."""
        u_task = task_acceleration(tool, m, self.gains, u_force)  # (5, N)
        if not tracking.all():  # the safe stop's on X, Y, Z (it changes the state of stopped runs only)
            stop = self.safety.stop_acceleration(tool.p, tool.v_lin, m.force[2], m.tissue_p, u_task[:2])
            u_task[:3] = np.where(tracking, u_task[:3], stop)
        u_task = self.safety.saturate_acceleration(u_task)
        # cancel the measured contact force while tracking only (CartesianController._command: why)
        cancel = np.where(tracking, m.force, 0.0)
        with np.errstate(all="ignore"):
            wrench, u_task = task_wrench(tool.Mx, tool.bias, u_task, cancel, self.safety.limits.wrench_limit)
        return wrench.T, u_task.T


def make_controller_batch(vs: list) -> ControllerBatch:
    """The adaptive_force_controller dicts of N runs (any mix of laws: batch/laws.py)."""
    return ControllerBatch(vs)
