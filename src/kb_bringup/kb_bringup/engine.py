"""The in-process engine: the same core modules as the nodes, chained without ROS transport.

Each period does what the node pipeline does, in the same order and with the same float64
values (messages carry float64 exactly), so for the same parameters and seed it gives the same
contact force at every stamp. `run(plan)` returns the trace as numpy arrays; kb_run
--engine inprocess also writes them as a bag with the pipeline's loop topics, and on /diagnostics
the controller's status (once a simulated second, and when the safe stop latches).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rosbags.typesys import Stores, get_typestore

from d2m2_description.model import JOINT_NAMES
from kb_bringup.bag_process import BagProcess
from kb_bringup.suite import CONTROLLER, EXTRA_TOPICS, loop_topics
from kb_common.stamps import NS, period_ns, seconds
from kb_force_control import config as control
from kb_force_control.cartesian import Measurement
from kb_force_control.kalman import SensorFault
from kb_tissue_sim import config as world
from kb_tissue_sim.plant import tool_quaternion_xyzw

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
                        *self.tissue_filter.update(tracked.position, tracked.velocity, tracked.acceleration),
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


def period_row(result) -> np.ndarray:
    """A step result of Loop as one float64 row, laid out as period_bag.ROW."""
    (tool, state), c, (f_hat, f_hat_dot), reference, cmd = result
    return np.concatenate((tool.p, tool_quaternion_xyzw(tool.R), tool.v_lin, tool.omega, c.tissue.position,
                           c.tissue.velocity, c.tissue.acceleration, c.tracked.position, c.tracked.velocity,
                           c.tracked.acceleration, c.force, c.measured, f_hat, f_hat_dot,
                           reference, cmd.wrench, cmd.u_task, cmd.theta_hat, state.q, state.v))


DIAGNOSTICS = dict(EXTRA_TOPICS)["/diagnostics"]
_TYPES = get_typestore(Stores.ROS2_JAZZY)


def controller_status(ns: int, controller, periods: int) -> bytes:
    """The controller's /diagnostics at ns, as its node gives it (level, message, mode, θ̂), CDR."""
    T, (stopped, message, extra) = _TYPES.types, controller.status()
    Status = T["diagnostic_msgs/msg/DiagnosticStatus"]
    values = {"periods": periods, "sim time (s)": f"{seconds(ns):.3f}", **extra}
    status = Status(level=Status.ERROR if stopped else Status.OK, name=CONTROLLER,
                    message=message, hardware_id="kb_force_control_suite",
                    values=[T["diagnostic_msgs/msg/KeyValue"](key=k, value=str(v)) for k, v in values.items()])
    stamp = T["builtin_interfaces/msg/Time"](sec=ns // NS, nanosec=ns % NS)
    header = T["std_msgs/msg/Header"](stamp=stamp, frame_id="")
    return bytes(_TYPES.serialize_cdr(T[DIAGNOSTICS](header=header, status=[status]), DIAGNOSTICS))


class BagWriter:
    """on_step for `run` of loop: each period's messages as the nodes publish them, same topics,
    written by a child process (BagProcess) while the loop runs on: this process hands over one
    row of numbers per period and the child encodes the messages; BagError if the bag cannot be
    written. /diagnostics gets the controller's status once a simulated second and when the
    safe stop latches or the oscillation guard steps (the node publishes it once a wall second, and
    at either)."""

    def __init__(self, path: str, values: dict, custom_data: dict, loop: Loop):
        frame = values["d2m2_plant"]["frame_id"]
        self.bag = BagProcess(path, (*loop_topics(), ("/diagnostics", DIAGNOSTICS)), custom_data,
                              expand="kb_bringup.period_bag:period_messages", expand_args=(frame, JOINT_NAMES))
        self.controller = loop.controller
        self.periods, self._second, self._stopped, self._steps = 0, -1, False, 0

    def __call__(self, ns: int, result):
        self.bag.write(ns, period_row(result).tobytes())
        self.periods += 1
        latched = self.controller.safety.stopped and not self._stopped
        stepped = self.controller.guard.steps_taken != self._steps  # an oscillation guard's gain step
        if latched or stepped or ns // NS != self._second:
            self._second, self._stopped = ns // NS, self.controller.safety.stopped
            self._steps = self.controller.guard.steps_taken
            self.bag.write_raw("/diagnostics", ns, controller_status(ns, self.controller, self.periods))

    def close(self):
        self.bag.close()
