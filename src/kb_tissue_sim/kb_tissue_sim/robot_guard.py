"""The robot's own limits, which trust no controller: a drive's wrench limit and an independent
safety monitor on the true contact force (docs/SAFETY.md, docs/SECURITY.md). No ROS.

- Every commanded wrench is clipped to `max_force` (norm of the force, N) and `max_torque` (norm
  of the torque, N·m) before it becomes joint torques; `clipped` counts the periods that were.
- When the true contact force (the tissue's on the tool, +Z), predicted `horizon` ahead from its
  rate (the median of the last five periods'), passes `contact_force_limit`, when the tool moves faster than `max_speed`, or a node trips it (`trip`, e.g. a foreign publisher on the robot's inputs), the guard latches for
  the run and replaces every later command by its own, computed on the robot's own model: it
  retracts along the contact normal (+Z) at `retract_speed` (X, Y and the tool axis braked)
  until the contact force is below `release_force`, then holds `clearance` above that point.
  Retract, not hold in place: the tissue beats and breathes under a held tool, and holding at the
  limit let that motion push the force further up.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from d2m2_description.model import TASK_ROWS, dynamics_terms, operational_space
from kb_common.runs import dot, every, select

KP = 2500.0  # 1/s², position hold of the guard's stop (critically damped with KD)
KD = 100.0  # 1/s (0.1 per 1 ms period: well within the discrete loop's stability), velocity tracking and damping of the guard's stop


@dataclass(frozen=True)
class GuardLimits:
    max_force: float  # N, norm of the commanded force at the tool tip
    max_torque: float  # N·m, norm of the commanded torque at the tool tip
    contact_force_limit: float  # N, true contact force that latches the guard's stop
    horizon: float  # s, the guard trips when the force predicted this far ahead (F + horizon·Ḟ) passes the limit
    max_speed: float  # m/s, tool-tip speed that latches the guard's stop (a robot flung away comes back down)
    release_force: float  # N, the stop retracts until the contact force is below this
    retract_speed: float  # m/s, along +Z
    clearance: float  # m, held above the point of release


def clip_norm(x: np.ndarray, limit) -> tuple:
    """(x scaled down to the norm limit if above it, whether it was): one run (3,) or N (3, N)."""
    norm = np.sqrt(dot(x, x))
    over = norm > limit
    if every(~over):
        return x, over
    return select(over, x * (limit / select(over, norm, 1.0)), x), over


RATE_PERIODS = 5  # the force rates the guard's prediction takes the median of


def sustained_rate(rates):
    """The rise the prediction extrapolates, N/s: the median of the last RATE_PERIODS periods'
    force rates (0 if it falls), floats or (N,) arrays. A force step of one or two periods (first
    contact with a damped memoryless tissue, F = b·ẋc: 1.1 N in 1 ms, 22.9 N predicted in 20 ms)
    or a spike is not a rise that goes on; a rise that goes on trips two periods later (2 ms of the
    horizon's 20), also when the rate alternates about its trend from period to period (a tool
    chattering against beating tissue). One run in plain Python: np.median costs 60 µs a call
    here, sorted() 0.9 µs; the middle of an odd count is np.sort's over runs."""
    middle = len(rates) // 2
    if isinstance(rates[0], np.ndarray):
        return np.maximum(np.sort(rates, axis=0)[middle], 0.0)
    return max(sorted(rates)[middle], 0.0)


def force_rate(t, f_e, last_t, last_f):
    """The contact force's rate over the last period, N/s (floats or (N,) arrays); 0 without a
    previous period (last_t nan) or when t is not later than it."""
    later = t > last_t
    return select(later, (f_e - last_f) / select(later, t - last_t, 1.0), 0.0)


def tool_speed(v_lin: np.ndarray):
    """|v|, m/s: one run (3,) or N (3, N)."""
    return np.sqrt(dot(v_lin, v_lin))


class RateState(NamedTuple):
    """The force rate's memory: floats for one run, (N,) arrays for N (kb_common.runs)."""
    last_t: float = math.nan  # s, the previous period (nan: none yet)
    last_f: float = 0.0  # N, its contact force
    rates: tuple = (0.0,) * (RATE_PERIODS - 1)  # N/s, the force rates of the periods before this one


def predict_force(limits: GuardLimits, s: RateState, t: float, f_e) -> tuple:
    """(next state, the sustained rise, the force predicted `horizon` ahead) at t with f_e."""
    rate = force_rate(t, f_e, s.last_t, s.last_f)
    rising = sustained_rate((rate, *s.rates))
    return RateState(t, f_e, (rate, *s.rates[:-1])), rising, f_e + limits.horizon * rising


def speed_reason(speed: float, limits: GuardLimits) -> str:
    return f"tool speed {speed:.3f} m/s above the robot's limit {limits.max_speed:g} m/s"


def force_reason(f_e: float, rate: float, predicted: float, limits: GuardLimits) -> str:
    return (f"true contact force {f_e:.3f} N rising at {rate:.1f} N/s: predicted {predicted:.3f} N in "
            f"{limits.horizon:g} s, above the robot's limit {limits.contact_force_limit:g} N")


class RobotGuard:
    """command(wrench, f_contact, t, model, data, state, tool) -> the wrench the robot applies."""

    def __init__(self, limits: GuardLimits):
        self.limits = limits
        self.clipped = 0  # periods whose command was above max_force or max_torque (clipped, or not used: stopped)
        self.stop_time = None  # s, when the guard latched
        self.reason = ""
        self.retracting = True
        self._hold = None
        self.rate = RateState()

    @property
    def stopped(self) -> bool:
        return self.stop_time is not None

    def trip(self, t: float, reason: str):
        """Latch the guard's stop (the first reason is kept)."""
        if not self.stopped:
            self.stop_time, self.reason = t, reason

    def summary(self) -> str:
        if self.stopped:
            return f"ROBOT GUARD STOP since t = {self.stop_time:.3f} s: {self.reason}"
        return "guard armed"

    def command(self, wrench: np.ndarray, f_contact: np.ndarray, t: float, model, data, state, tool) -> np.ndarray:
        f_e = float(f_contact[2])
        self._check(t, f_e, tool)
        force, clipped_f = clip_norm(wrench[:3], self.limits.max_force)
        torque, clipped_t = clip_norm(wrench[3:], self.limits.max_torque)
        if clipped_f or clipped_t:  # counted in the stop too: it shows who commanded what
            self.clipped += 1
            wrench = np.concatenate((force, torque))
        if self.stopped:  # the guard's own command: only the joints' effort limits (Plant) bound it
            return self.stop_wrench(f_e, model, data, state, tool)
        return wrench

    def _check(self, t: float, f_e: float, tool):
        """Trip on the force predicted `horizon` ahead (the robot must brake before the limit: a
        tool moving into the tissue goes on pushing while it brakes), and on the tool's speed."""
        speed = float(tool_speed(tool.v_lin))
        if speed > self.limits.max_speed:
            self.trip(t, speed_reason(speed, self.limits))
        self.rate, rising, predicted = predict_force(self.limits, self.rate, t, f_e)
        if predicted > self.limits.contact_force_limit:
            self.trip(t, force_reason(f_e, rising, predicted, self.limits))

    def stop_wrench(self, f_e: float, model, data, state, tool) -> np.ndarray:
        """Fa = Mx·u + bias on the robot's own model (eq. 3-5): retract, then hold; the tissue's
        push is not cancelled, it helps the retract."""
        lim = self.limits
        if self.retracting and f_e < lim.release_force:
            self.retracting = False
            self._hold = tool.p + np.array((0.0, 0.0, lim.clearance))
        u = np.empty(5)
        if self.retracting:
            u[:3] = KD * (np.array((0.0, 0.0, lim.retract_speed)) - tool.v_lin)
        else:
            u[:3] = KP * (self._hold - tool.p) - KD * tool.v_lin
        u[3:] = -KD * tool.omega[:2]
        rows = list(TASK_ROWS)
        M, h = dynamics_terms(model, data, state.q, state.v)
        Mx, bias = operational_space(M, h, tool.J[rows], tool.Jdot_qdot[rows])
        wrench = np.zeros(6)
        wrench[rows] = Mx @ u + bias
        return wrench
