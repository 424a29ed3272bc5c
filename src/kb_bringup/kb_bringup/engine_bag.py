"""The in-process engine's bag (kb_run --engine inprocess): each period's row of numbers handed
to the bag writer process (period_bag.py encodes the messages there), and the controller's
/diagnostics status, as the nodes publish them."""
from __future__ import annotations

import numpy as np
from rosbags.typesys import Stores, get_typestore

from d2m2_description.model import JOINT_NAMES
from kb_bringup.bag_process import BagProcess
from kb_common import topics
from kb_common.stamps import NS, seconds
from kb_tissue_sim.plant import tool_quaternion_xyzw
from kb_suite.engine import Loop
from kb_suite.suite import CONTROLLER, EXTRA_TOPICS, loop_topics


def period_row(result) -> np.ndarray:
    """A step result of Loop as one float64 row, laid out as period_bag.ROW."""
    (tool, state), c, (f_hat, f_hat_dot), reference, cmd = result
    return np.concatenate((tool.p, tool_quaternion_xyzw(tool.R), tool.v_lin, tool.omega, c.tissue.position,
                           c.tissue.velocity, c.tissue.acceleration, c.tracked.position, c.tracked.velocity,
                           c.tracked.acceleration, c.force, c.measured, f_hat, f_hat_dot,
                           reference, cmd.wrench, cmd.u_task, cmd.theta_hat, state.q, state.v))


DIAGNOSTICS = dict(EXTRA_TOPICS)[topics.DIAGNOSTICS]
_TYPES = get_typestore(Stores.ROS2_JAZZY)


def controller_status(ns: int, controller, periods: int) -> bytes:
    """The controller's /diagnostics at ns, as its node gives it (level, message, mode, θ̂), CDR."""
    T, (stopped, message, extra) = _TYPES.types, controller.status()
    Status = T["diagnostic_msgs/msg/DiagnosticStatus"]
    values = {"periods": periods, "sim time (s)": f"{seconds(ns):.3f}", **extra}
    status = Status(level=Status.ERROR if stopped else Status.OK, name=CONTROLLER,
                    message=message, hardware_id=topics.HARDWARE_ID,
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
        self.bag = BagProcess(path, (*loop_topics(), (topics.DIAGNOSTICS, DIAGNOSTICS)), custom_data,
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
            self.bag.write_raw(topics.DIAGNOSTICS, ns, controller_status(ns, self.controller, self.periods))

    def close(self):
        self.bag.close()
