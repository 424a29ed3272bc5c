"""Cartesian controller of the D2M2 tool tip: force on Z, tissue tracking on X/Y, tool axis down.

Composes the 5-D task acceleration u (tip x, y, z; world ωx, ωy tilting the tool axis) and turns
it into the actuated wrench by feedback linearization on the controller's own model (eq. 4):
Fa = −f_tissue + Mx·u + Cx·ẋ + gx, so that ẍ = u (eq. 5). Along Z the force law (eq. 14) gives u;
the inward contact normal is −Z, hence u_z = −u_force and x_dot = −ż_tool.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from d2m2_description.model import TASK_ROWS, TOOL_DOWN, dynamics_terms, operational_space, tool_kinematics
from kb_common.runs import matvec
from kb_force_control.force_law import ForceInputs, ForceOutput
from kb_force_control.oscillation_guard import OscillationGuard
from kb_force_control.safety import SafetySupervisor, track_xy, translation_scale

ROWS = np.array(TASK_ROWS)
NON_FINITE = "the force law gave a non-finite command"


@dataclass(frozen=True)
class TrackingGains:
    kp: float  # 1/s², tissue-point tracking on X, Y
    kd: float  # 1/s
    kp_axis: float  # 1/s², tool-axis alignment
    kd_axis: float  # 1/s


@dataclass(frozen=True)
class Measurement:
    q: np.ndarray  # joint positions (5,), rad
    v: np.ndarray  # joint velocities (5,), rad/s
    tissue_p: np.ndarray  # tracked tissue point, m, world
    tissue_v: np.ndarray
    tissue_a: np.ndarray
    force: np.ndarray  # filtered force of the tissue on the tool, N, world
    force_rate: np.ndarray  # its time derivative, N/s
    reference: tuple  # (Fd, Ḟd, F̈d)


@dataclass(frozen=True)
class Command:
    wrench: np.ndarray  # (6,) actuated force (N) and torque (N·m) at the tool tip, world axes
    u_task: np.ndarray  # (5,) task acceleration: m/s² (x, y, z), rad/s² (ωx, ωy)
    theta_hat: np.ndarray  # (3,) the estimates used this period
    force: ForceOutput | None = None  # the force law's internals (u, s, ΔF); None in the safe stop (and the batch's)


def axis_acceleration(R, omega, kp_axis, kd_axis) -> np.ndarray:
    """Keep the tool axis (tool +z, out of the tool) pointing down: PD on its tilt (z × d)[:2];
    one run (R (3, 3)) or N (R (3, 3, N), the gains (N,))."""
    z, d = R[:, 2], TOOL_DOWN
    tilt = np.array((z[1] * d[2] - z[2] * d[1], z[2] * d[0] - z[0] * d[2]))  # no np.cross overhead
    return kp_axis * tilt - kd_axis * omega[:2]


def force_inputs(tool, m: Measurement) -> ForceInputs:
    """What the force law reads along the contact normal (−Z: x_dot = −ż_tool) from the tool and
    the measurement: floats for one run, (N,) for N (their vectors (3, N))."""
    f_d, f_d_dot, f_d_ddot = m.reference
    return ForceInputs(f_e=m.force[2], f_e_dot=m.force_rate[2], f_d=f_d, f_d_dot=f_d_dot, f_d_ddot=f_d_ddot,
                       x_dot=-tool.v_lin[2], x_t_dot=m.tissue_v[2], x_t_ddot=m.tissue_a[2],
                       x_c=m.tissue_p[2] - tool.p[2])


def task_acceleration(tool, m: Measurement, g: TrackingGains, u_force) -> np.ndarray:
    """Tracking's task acceleration, (5,) or (5, N): X, Y follow the tissue point (track_xy), Z is
    the force law's −u, the tool axis is kept down (g: one run's gains, or the N runs' stacked)."""
    u = np.empty((5, *tool.p.shape[1:]))
    u[:2] = track_xy(tool.p, tool.v_lin, m.tissue_p, m.tissue_v, m.tissue_a, g.kp, g.kd)
    u[2] = -u_force
    u[3:] = axis_acceleration(tool.R, tool.omega, g.kp_axis, g.kd_axis)
    return u


def task_wrench(Mx, bias, u_task, cancel, wrench_limit) -> tuple:
    """(wrench (6,), u_task) of eq. 4 from the saturated task acceleration: u_xyz scaled down to the
    wrench limit (safety.translation_scale), Fa = Mx·u + bias − cancel on TASK_ROWS; one run or N
    (Mx (5, 5, N), the vectors (k, N))."""
    u_task[:3] *= translation_scale(Mx, bias, u_task, cancel, wrench_limit)
    f_task = matvec(Mx, u_task) + bias
    f_task[:3] -= cancel
    wrench = np.zeros((6, *f_task.shape[1:]))
    wrench[ROWS] = f_task
    return wrench, u_task


class CartesianController:
    """update(t, measurement, period) -> Command; the force law is `self.law` (configure/reset),
    the safety supervisor `self.safety` (force limit, latched safe stop, saturation)."""

    def __init__(self, model, law, tracking: TrackingGains, safety: SafetySupervisor, guard: OscillationGuard):
        self.model = model
        self.guard = guard
        self.data = model.createData()
        self.law = law
        self.tracking = tracking
        self.safety = safety

    def status(self) -> tuple[bool, str, dict]:
        """(safe stop latched, the state in one line, its mode and θ̂): the controller's /diagnostics."""
        return self.safety.stopped, self.safety.summary(), {
            "mode": self.safety.mode.label, "theta_hat": [round(float(x), 6) for x in self.law.theta_hat],
            "oscillation guard": self.guard.summary()}

    def update(self, t: float, m: Measurement, period: float) -> Command:
        M, h = dynamics_terms(self.model, self.data, m.q, m.v)
        tool = tool_kinematics(self.model, self.data, m.q, m.v)
        self.safety.check_force(t, m.force[2])
        command = self._command(M, h, tool, m, period)
        if command.force is not None:  # tracking: the guard judges the law's command (from the next period)
            self._guard(t, command.force.u, period)
        if not np.isfinite(command.wrench).all():  # never send it: stop safely instead
            self.safety.trigger(t, NON_FINITE)
            command = self._command(M, h, tool, m, period)
        return command

    def _guard(self, t: float, u: float, period: float):
        action = self.guard.observe(t, u, period)
        if action == "soften":
            self.law.soften(self.guard.settings.factor)
        elif action == "stop":
            self.safety.trigger(t, self.guard.stop_reason)

    def _command(self, M, h, tool, m: Measurement, period: float) -> Command:
        force = None
        if self.safety.stopped:
            u_task = self.safety.stop_acceleration(tool, m.force[2], m.tissue_p, m.tissue_v, m.tissue_a, self.tracking)
            g = self.tracking
            u_task[3:] = axis_acceleration(tool.R, tool.omega, g.kp_axis, g.kd_axis)
        else:
            force = self.law.update(force_inputs(tool, m), period)
            u_task = task_acceleration(tool, m, self.tracking, force.u)
        u_task = self.safety.saturate_acceleration(u_task)
        Mx, bias = operational_space(M, h, tool.J[ROWS], tool.Jdot_qdot[ROWS])
        # Cancel the measured contact force (eq. 4) while tracking, where it is below force_limit; in
        # the safe stop the tissue's push is left to help the retract (a glitch of the sensor must
        # never make the robot push harder).
        cancel = np.zeros(3) if self.safety.stopped else m.force
        wrench, u_task = task_wrench(Mx, bias, u_task, cancel, self.safety.limits.wrench_limit)
        theta_hat = force.theta_hat if force is not None else self.law.theta_hat.copy()
        return Command(wrench=wrench, u_task=u_task, theta_hat=theta_hat, force=force)
