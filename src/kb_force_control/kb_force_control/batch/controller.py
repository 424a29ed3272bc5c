"""make_controller_batch: cartesian.CartesianController over N runs (force law, safety supervisor,
oscillation guard), update(t, BatchMeasurement, period) -> BatchCommand.

The single controller's period, over masks: the force limit; the law for the runs still tracking
(the others' law state untouched); the task acceleration (tracking, or the safe stop's retract /
hold) and its saturations; the guard on the tracking runs' u (soften, or stop from the next
period); a non-finite wrench latches the safe stop and that run's command is made again in it.
"""
from __future__ import annotations

import numpy as np

from d2m2_description.batch import Dynamics
from d2m2_description.model import TOOL_DOWN, load_model
from kb_force_control import config
from kb_force_control.batch import BatchCommand, BatchMeasurement
from kb_force_control.batch.dynamics import ROWS, BatchTool, tool_terms
from kb_force_control.batch.guard import GuardBatch
from kb_force_control.batch.laws import make_law_batch
from kb_force_control.batch.safety import SafetyBatch
from kb_force_control.force_law import ForceInputs
from kb_force_control.safety import track_xy

NON_FINITE = "the force law gave a non-finite command"


class ControllerBatch:
    def __init__(self, vs: list):
        self.dynamics = Dynamics(load_model())  # the runs' models are this one, mass-scaled
        self.scale = np.array([v["model_mass_scale"] for v in vs], float)
        self.law = make_law_batch(vs)
        gains = [config.tracking_gains(v) for v in vs]
        self.gains = np.array([(g.kp, g.kd, g.kp_axis, g.kd_axis) for g in gains], float)  # (N, 4)
        self.safety = SafetyBatch([config.safety_limits(v) for v in vs])
        self.guard = GuardBatch([config.guard_settings(v) for v in vs])

    def keep(self, idx):
        idx = np.asarray(idx, int)
        self.scale = self.scale[idx]
        self.gains = self.gains[idx]
        for part in (self.law, self.safety, self.guard):
            part.keep(idx)

    @property
    def stopped(self) -> np.ndarray:
        return self.safety.stopped

    @property
    def stop_time(self) -> np.ndarray:
        return self.safety.stop_time

    @property
    def stop_reason(self) -> list:
        return self.safety.reason

    def update(self, t: float, m: BatchMeasurement, period: float) -> BatchCommand:
        tool = tool_terms(self.dynamics, self.scale, m.q, m.v)
        self.safety.check_force(t, m.force[:, 2])
        tracking = ~self.safety.stopped
        with np.errstate(all="ignore"):
            u_force, theta = self.law.update(self._force_inputs(tool, m), period, tracking)
        wrench, u_task = self._command(tool, m, tracking, u_force)
        theta = np.where(tracking[:, None], theta, self.law.theta_hat)
        soften, stop = self.guard.observe(t, u_force, period, tracking)
        self.law.soften(soften, self.guard.factor)
        self.safety.trigger(t, stop, lambda i: self.guard.stop_reason[i])
        bad = ~np.isfinite(wrench).all(axis=1)
        if bad.any():  # never send it: stop safely instead, this period
            self.safety.trigger(t, bad, NON_FINITE)
            again, u_again = self._command(tool, m, np.zeros_like(bad), u_force)
            wrench, u_task = np.where(bad[:, None], again, wrench), np.where(bad[:, None], u_again, u_task)
            theta = np.where(bad[:, None], self.law.theta_hat, theta)
        return BatchCommand(wrench=wrench, u_task=u_task, theta_hat=theta)

    @staticmethod
    def _force_inputs(tool: BatchTool, m: BatchMeasurement) -> ForceInputs:
        f_d, f_d_dot, f_d_ddot = m.reference
        return ForceInputs(f_e=m.force[:, 2], f_e_dot=m.force_rate[:, 2], f_d=f_d, f_d_dot=f_d_dot,
                           f_d_ddot=f_d_ddot, x_dot=-tool.v_lin[:, 2], x_t_dot=m.tissue_v[:, 2],
                           x_t_ddot=m.tissue_a[:, 2], x_c=m.tissue_p[:, 2] - tool.p[:, 2])

    def _command(self, tool: BatchTool, m: BatchMeasurement, tracking: np.ndarray, u_force: np.ndarray):
        """(wrench (N, 6), u_task (N, 5)): tracking rows from the law's u, the others the safe stop's."""
        kp, kd = self.gains[:, :1], self.gains[:, 1:2]
        tracked = track_xy(tool.p, tool.v_lin, m.tissue_p, m.tissue_v, m.tissue_a, kp, kd)
        if tracking.all():  # no safe stop to compute (it changes the state of stopped runs only)
            u_task = np.empty((len(tracking), 5))
        else:
            u_task = self.safety.stop_acceleration(tool.p, tool.v_lin, m.force[:, 2], m.tissue_p, tracked)
        u_task[:, :2] = np.where(tracking[:, None], tracked, u_task[:, :2])
        u_task[:, 2] = np.where(tracking, -u_force, u_task[:, 2])
        u_task[:, 3:] = self._axis_acceleration(tool)
        u_task = self.safety.saturate_acceleration(u_task)
        # cancel the measured contact force while tracking only (CartesianController._command: why)
        cancel = np.where(tracking[:, None], m.force, 0.0)
        with np.errstate(all="ignore"):
            u_task[:, :3] *= self.safety.translation_scale(tool.Mx, tool.bias, u_task, cancel)[:, None]
            f_task = np.einsum("nij,nj->ni", tool.Mx, u_task) + tool.bias
        f_task[:, :3] -= cancel
        wrench = np.zeros((len(u_task), 6))
        wrench[:, ROWS] = f_task
        return wrench, u_task

    def _axis_acceleration(self, tool: BatchTool) -> np.ndarray:
        """Keep the tool axis down: PD on its tilt (z × d)[:2] (CartesianController._axis_acceleration)."""
        z, d = tool.R[:, :, 2], TOOL_DOWN
        tilt = np.stack((z[:, 1] * d[2] - z[:, 2] * d[1], z[:, 2] * d[0] - z[:, 0] * d[2]), axis=1)
        return self.gains[:, 2:3] * tilt - self.gains[:, 3:4] * tool.omega[:, :2]


def make_controller_batch(vs: list) -> ControllerBatch:
    """The adaptive_force_controller dicts of N runs (any mix of laws: batch/laws.py)."""
    return ControllerBatch(vs)
