"""Safety supervisor of the Cartesian controller: limits, latched safe stop, saturation.

Nothing that breaks makes the robot push harder: above `force_limit` (or on any fault named by
the node: stale or invalid inputs, a non-finite command) the controller leaves force tracking for
a latched safe stop: it retracts along the contact normal (+Z, away from the tissue) at
`retract_speed` until the measured force is below `release_force`, then moves to `clearance` above
the tracked tissue point (beyond the tissue's own motion) and holds that position.
Every command is saturated: task accelerations to `u_limit`; and the actuated force to
`wrench_limit` by scaling the translational acceleration (the command stays dynamically
consistent: clipping the wrench itself would leave the tool-axis torque unbalanced).
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from kb_common.runs import clip, dot, matvec, select
from kb_common.safe_stop import format_safe_stop

STOP_KP = 400.0  # 1/s², position hold in the safe stop
STOP_KD = 40.0  # 1/s, velocity tracking and damping in the safe stop


class Mode(IntEnum):
    """The supervisor's mode (an int per run in the batch)."""
    TRACKING = 0
    RETRACT = 1
    HOLD = 2

    @property
    def label(self) -> str:
        return ("tracking", "safe stop: retracting", "safe stop: holding")[self]


@dataclass(frozen=True)
class SafetyLimits:
    force_limit: float  # N
    release_force: float  # N
    retract_speed: float  # m/s
    u_limit: float  # m/s² (and rad/s²) per task axis
    wrench_limit: float  # N, norm of the actuated force
    clearance: float = 0.02  # m, retreat beyond the release point before holding

    def __post_init__(self):
        if not 0.0 <= self.release_force < self.force_limit:
            raise ValueError("release_force must be >= 0 and below force_limit")


def hold_point(p: np.ndarray, tissue_p: np.ndarray, clearance):
    """Where the safe stop holds, m: `clearance` above the tool or the tracked tissue point,
    whichever is higher (the force can drop below the release threshold while the tool is still
    in the tissue: the viscous part of eq. 6 while retracting); (3,) or (3, N)."""
    hold = np.array(p, float)
    hold[2] = np.maximum(p[2], tissue_p[2]) + clearance
    return hold


def retract_z(v_lin: np.ndarray, retract_speed):
    """The retract's acceleration on Z, m/s²: track retract_speed upwards."""
    return STOP_KD * (retract_speed - v_lin[2])


def hold_acceleration(hold: np.ndarray, p: np.ndarray, v_lin: np.ndarray) -> np.ndarray:
    """The hold's acceleration on X, Y, Z, m/s²: PD on the held point."""
    return STOP_KP * (hold - p) - STOP_KD * v_lin


def track_xy(p, v_lin, tissue_p, tissue_v, tissue_a, kp, kd) -> np.ndarray:
    """The tissue tracking's acceleration on X, Y, m/s² (tracking and retracting); (2,) or (2, N)
    with kp, kd floats or (N,)."""
    return tissue_a[:2] + kd * (tissue_v[:2] - v_lin[:2]) + kp * (tissue_p[:2] - p[:2])


def force_reason(f_e: float, force_limit: float) -> str:
    return f"contact force {f_e:.3f} N above the limit {force_limit:g} N"


def stop_step(limits: SafetyLimits, mode, hold, p, v_lin, f_e, tissue_p, tissue_track):
    """One period of the latched safe stop: retract on Z (X, Y follow the tissue: tissue_track,
    track_xy's), then, once f_e is below release_force, hold `hold_point`. -> (mode, hold, u on
    X, Y, Z): one run (hold (3,)) or N (hold (3, N), mode and f_e (N,), limits stacked)."""
    release = (mode == Mode.RETRACT) & (f_e < limits.release_force)
    hold = select(release, hold_point(p, tissue_p, limits.clearance), hold)
    mode = select(release, Mode.HOLD, mode)
    retract = mode == Mode.RETRACT
    held = hold_acceleration(hold, p, v_lin)
    u = held.copy()
    u[:2] = select(retract, tissue_track, held[:2])
    u[2] = select(retract, retract_z(v_lin, limits.retract_speed), held[2])
    return mode, hold, u


def saturate(u: np.ndarray, u_limit) -> np.ndarray:
    """u within ±u_limit per task axis (np.clip, at a third of its cost); u (5,) or (5, N)."""
    return np.minimum(np.maximum(u, -u_limit), u_limit)


def translation_scale(Mx, bias, u, f_measured, wrench_limit):
    """The largest λ in [0, 1] such that the actuated force of Mx·[λ·u_xyz, u_axis] + bias − f
    stays within wrench_limit (0 if even the gravity and contact terms exceed it; nan with a nan
    input): one run (Mx (5, 5)) or N (Mx (5, 5, N), wrench_limit (N,))."""
    a = matvec(Mx[:3, 3:], u[3:]) + bias[:3] - f_measured  # the force without translational acceleration
    b = matvec(Mx[:3, :3], u[:3])
    limit2 = wrench_limit * wrench_limit
    full = a + b
    inside = dot(full, full) <= limit2
    if inside.all():  # the usual period: no root to take (inside: a numpy bool, or (N,))
        return 1.0
    # |a + λ b|² = limit²: b·b λ² + 2 a·b λ + a·a − limit² = 0, largest root, clipped to [0, 1]
    bb, ab, aa = dot(b, b), dot(a, b), dot(a, a) - limit2
    disc = ab * ab - bb * aa
    none = (bb == 0.0) | (disc < 0.0)
    root = clip((-ab + np.sqrt(np.maximum(disc, 0.0))) / select(bb == 0.0, 1.0, bb), 0.0, 1.0)
    return select(inside, 1.0, select(none, 0.0, root))


class SafetySupervisor:
    def __init__(self, limits: SafetyLimits):
        self.limits = limits
        self.mode = Mode.TRACKING
        self.reason = ""
        self.stop_time = None  # s, when the safe stop latched
        self.hold = np.zeros(3)  # m, the held position (HOLD)

    @property
    def stopped(self) -> bool:
        return self.mode is not Mode.TRACKING

    def summary(self) -> str:
        """The state in one line, as the controller's /diagnostics gives it."""
        if self.stopped:
            return format_safe_stop(self.stop_time, self.reason)
        return "tracking the force reference"

    def trigger(self, t: float, reason: str):
        """Latch the safe stop (the first reason is kept)."""
        if not self.stopped:
            self.mode, self.reason, self.stop_time = Mode.RETRACT, reason, t

    def check_force(self, t: float, f_e: float):
        if f_e > self.limits.force_limit:
            self.trigger(t, force_reason(f_e, self.limits.force_limit))

    def stop_acceleration(self, tool, f_e: float, tissue_p, tissue_v, tissue_a, tracking) -> np.ndarray:
        """Task acceleration of the safe stop (stop_step). The tool-axis part (u[3:]) is the
        caller's: it keeps the tool axis down as in tracking."""
        u = np.zeros(5)
        tissue_track = track_xy(tool.p, tool.v_lin, tissue_p, tissue_v, tissue_a, tracking.kp, tracking.kd)
        self.mode, self.hold, u[:3] = stop_step(self.limits, self.mode, self.hold, tool.p, tool.v_lin, f_e, tissue_p,
                                                tissue_track)
        return u

    def saturate_acceleration(self, u: np.ndarray) -> np.ndarray:
        return saturate(u, self.limits.u_limit)
