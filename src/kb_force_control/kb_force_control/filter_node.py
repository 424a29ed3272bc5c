"""force_filter: Kalman filter of the raw force sensor reading (a managed, lifecycle node).

/force_sensor/wrench_raw (stamp t) -> /force_sensor/wrench_filtered (F̂) and
/force_sensor/wrench_rate (a WrenchStamped whose force holds dF̂/dt, N/s), both stamped t.
Configure builds the filter from the parameters; only an active filter publishes (inactive, it
pauses the lock-step loop: the period that came meanwhile is filtered when it is activated). `autostart` (default true) configures and activates it at start;
kb_run starts it with autostart false and drives the transitions itself.

In process (`in_process`, kb_controller_side): each period's F̂, dF̂/dt go to `deliver(ns, f_hat,
f_hat_dot)`, the controller's, and out on the two topics only for a recorder (kb_common.realtime.Outputs);
a SensorFault goes to `on_fault(ns, reason)` (the controller's safe stop) and the filter stops,
instead of ending the process.
"""
from __future__ import annotations

import sys

from geometry_msgs.msg import WrenchStamped
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from kb_common import msgs, node_main
from kb_common.diagnostics import ERROR, OK, WARN, NodeDiagnostics
from kb_common.graph_watch import watch_inputs
from kb_common.inbox import Inbox
from kb_common.lockstep import Readiness, Resender, unmatched
from kb_common.params import declare
from kb_common.qos import LOOP_QOS, input_qos
from kb_common.realtime import Outputs
from kb_common.node_main import RuntimeFailure
from kb_common.stamps import period_ns, seconds
from kb_common.topics import WRENCH_FILTERED, WRENCH_RATE, WRENCH_RAW
from kb_force_control.config import FILTER_PARAMS, make_filter
from kb_force_control.kalman import SensorFault


class ForceFilterNode(LifecycleNode):
    NODE_NAME = "force_filter"

    def __init__(self, in_process: bool = False):
        super().__init__(self.NODE_NAME)
        self.params = declare(self, FILTER_PARAMS)
        self.filter = None
        self.active = False
        self.deliver = self.on_fault = None  # in process: set by kb_controller_side
        self.stopped = None  # in process: the reason the filter stopped (a SensorFault)
        self._version = self.params.version
        self.frame_id = self.params["frame_id"]
        self._pub_filtered = self.create_publisher(WrenchStamped, WRENCH_FILTERED, LOOP_QOS)
        self._pub_rate = self.create_publisher(WrenchStamped, WRENCH_RATE, LOOP_QOS)
        self.outputs = Outputs((self._pub_filtered, self._pub_rate), always=not (in_process and self.params["realtime"]))
        self._held = None  # (stamp, inputs) of a period that came while inactive
        step_ns = period_ns(self.params["control_rate"])
        self.inbox = Inbox(("raw",), self._on_raw, self.frame_id, step_ns, lockstep=not self.params["realtime"])
        self.diagnostics = NodeDiagnostics(self, self._status, step_ns, self.inbox.rejected)
        msgs.subscribe(self, WrenchStamped, WRENCH_RAW, lambda m: self.inbox.offer("raw", m),
                       input_qos(self.params["realtime"]), self.inbox.rejected)
        self.readiness = Readiness(self, self.params["run_id"], lambda: self.active and not unmatched(self))
        self.resender = Resender(self, lambda: self.inbox.waiting_for() if self.active else None,
                                 enabled=not self.params["realtime"])
        watch_inputs(self, (WRENCH_RAW,), self.diagnostics)  # reported (the robot's guard bounds the force)
        if self.params["autostart"]:
            self.trigger_configure()
            self.trigger_activate()

    def on_configure(self, state) -> TransitionCallbackReturn:
        self.filter = make_filter(self.params.values)
        self._version = self.params.version
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state) -> TransitionCallbackReturn:
        self.active = True
        held, self._held = self._held, None
        if held is not None:  # the loop has waited for this period
            self._on_raw(*held)
        return super().on_activate(state)

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        self.active = False
        return super().on_deactivate(state)

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        self.filter = None
        return TransitionCallbackReturn.SUCCESS

    def _status(self):
        if self.stopped:
            return ERROR, f"stopped: {self.stopped}", {"coasted periods": self.filter.coasted}
        if not self.active:
            return WARN, "inactive (lifecycle): not filtering", {"coasted periods": 0}
        if self.filter.faulted:
            return ERROR, "faulted: the filter's state is not finite", {"coasted periods": self.filter.coasted}
        coasted = self.filter.coasted
        if coasted:
            return WARN, f"coasted over {coasted} rejected measurement(s)", {"coasted periods": coasted}
        return OK, "filtering", {"coasted periods": 0}

    def _on_raw(self, ns: int, m: dict):
        if not self.active:  # the inbox has moved on: keep the period for the activation
            self._held = (ns, m)
            return
        if self.stopped:
            return
        self.readiness.started()
        self.resender.done()
        if self.params.version != self._version:  # live retune, from this period on
            self._version = self.params.version
            self.filter.retune(self.params["jerk_density"], self.params["measurement_std"])
        raw = m["raw"]
        try:
            f_hat, f_hat_dot = self.filter.update(None if raw is None else msgs.vec(raw.wrench.force))
        except SensorFault as err:
            self._fault(ns, err)
            return
        self.diagnostics.tick(ns)
        if self.deliver is not None:
            self.deliver(ns, f_hat, f_hat_dot)
        values = {self._pub_filtered: f_hat, self._pub_rate: f_hat_dot}
        self.resender.publish(ns, [(pub, msgs.wrench(ns, self.frame_id, values[pub])) for pub in self.outputs.published()])

    def _fault(self, ns: int, err: SensorFault):
        """The filter cannot go on: the process ends (exit 1), or in process the filter stops and
        the controller latches its safe stop."""
        reason = f"at t = {seconds(ns):.3f} s: {err}"
        if self.on_fault is None:
            self.diagnostics.publish()
            raise RuntimeFailure(reason) from None
        self.stopped = reason
        self.get_logger().error(f"stopped: {reason}")
        self.diagnostics.publish()
        self.on_fault(ns, f"{self.NODE_NAME}: {err}")


def main(args=None):
    sys.exit(node_main.run(ForceFilterNode, args))


if __name__ == "__main__":
    main()
