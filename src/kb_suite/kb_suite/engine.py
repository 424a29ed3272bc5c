"""The in-process engine: the same core modules as the nodes, chained without ROS transport.

Each period does what the node pipeline does, in the same order and with the same float64
values (messages carry float64 exactly), so for the same parameters and seed it gives the same
contact force at every stamp. `run(plan)` returns the trace as numpy arrays; kb_run
--engine inprocess also writes them as a bag (kb_bringup.engine_bag) with the loop topics, and on /diagnostics
the controller's status (once a simulated second, and when the safe stop latches).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kb_common.stamps import period_ns, seconds
from kb_force_control import config as control
from kb_force_control.cartesian import Measurement
from kb_force_control.kalman import SensorFault
from kb_tissue_sim import config as world

TRACE_FIELDS = ("t", "f_e", "f_d", "f_raw", "u", "theta_hat", "tool_p", "tissue_p")


@dataclass
class Trace:
    t: np.ndarray  # s
    f_e: np.ndarray  # true contact force on Z, N
    f_d: np.ndarray  # desired force, N
    f_raw: np.ndarray  # sensor reading on Z, N
    u: np.ndarray  # the paper's u (along the inward normal), m/s²
    theta_hat: np.ndarray  # (n, 3)
    tool_p: np.ndarray  # (n, 3)
    tissue_p: np.ndarray  # (n, 3)
    safe_stop_at: float | None = None  # s, when the controller latched its safe stop
    safe_stop_reason: str = ""
    fault: str = ""  # why the run ended early (as force_filter would end it), or ""
    guard_stop: str = ""  # the robot's guard stop (kb_tissue_sim.robot_guard), or ""

    @property
    def error(self) -> np.ndarray:
        return self.f_e - self.f_d


class Loop:
    """One lock-step period at a time: tissue, filter, reference, controller, plant."""

    def __init__(self, values: dict):
        self.plant = world.make_plant(values["d2m2_plant"])
        self.tissue = world.make_tissue(values["tissue_sim"])
        self.filter = control.make_filter(values["force_filter"])
        self.reference = control.make_reference(values["force_reference"])
        self.controller = control.make_controller(values["adaptive_force_controller"])
        self.tissue_filter = control.make_tissue_filter(values["adaptive_force_controller"])
        self.period = 1.0 / values["adaptive_force_controller"]["control_rate"]

    def step(self, ns: int):
        """The period stamped ns; returns (contact, reference, command), then advances the plant."""
        t = seconds(ns)
        plant = self.plant
        contact = self.tissue.update(t, plant.tool.p, plant.tool.v_lin)
        measured = contact.measured if np.isfinite(contact.measured).all() else None  # as force_filter's inbox
        f_hat, f_hat_dot = self.filter.update(measured)
        reference = self.reference.sample(t)
        tracked = contact.tracked
        m = Measurement(plant.state.q, plant.state.v,
                        *self.tissue_filter.update(tracked.position, tracked.velocity, tracked.acceleration,
                                                     contact.tracked_at, t),
                        f_hat, f_hat_dot, reference)
        command = self.controller.update(t, m, self.period)
        state = (plant.tool, plant.state)
        plant.advance(command.wrench, contact.force)
        return state, contact, (f_hat, f_hat_dot), reference, command


def run(values: dict, duration: float, on_step=None, until=None, loop: Loop | None = None) -> Trace:
    """Run duration s, or until until() is true (checked before each period: a stop signal);
    on_step(ns, step result) sees every period (e.g. to write a bag). loop: the Loop of values to
    run, if the caller watches it (BagWriter)."""
    loop = loop or Loop(values)
    step_ns = period_ns(values["d2m2_plant"]["control_rate"])
    n = round(duration * 1e9 / step_ns)
    rec = {name: [] for name in TRACE_FIELDS}
    fault = ""
    for i in range(n):
        if until is not None and until():
            break
        ns = i * step_ns
        try:
            result = loop.step(ns)
        except SensorFault as err:
            fault = f"force_filter at t = {seconds(ns):.3f} s: {err}"
            break
        (tool, _), contact, _, reference, command = result
        if on_step is not None:
            on_step(ns, result)
        for name, value in zip(TRACE_FIELDS, (seconds(ns), contact.force[2], reference[0], contact.measured[2],
                                               -command.u_task[2], command.theta_hat, tool.p,
                                               contact.tissue.position)):
            rec[name].append(value)
    safety, guard = loop.controller.safety, loop.plant.guard
    return Trace(**{k: np.array(v) for k, v in rec.items()}, safe_stop_at=safety.stop_time,
                 safe_stop_reason=safety.reason, fault=fault, guard_stop=guard.summary() if guard.stopped else "")
