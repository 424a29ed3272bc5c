"""adaptive_force_controller: eq. 4 and 10-17, force tracking on Z, tissue tracking on X/Y.

Waits, each period t, for the robot's joint state, the tracked tissue point, the filtered force
and its rate and the force reference, all stamped t; publishes /d2m2/wrench_command (Fa) and,
for introspection, ~/parameter_estimates (θ̂1, θ̂2, θ̂3) and ~/control_input (the task
acceleration; the paper's u is −linear.z), all for the same period (in real time these two only
while they have a subscriber). With L1 = L2 = L3 = 0 it is
the fixed-parameter controller. Gains changed live apply from the next period. In real time
(`realtime`, against a robot driver: docs/HARDWARE.md) the tracker's newest sample is used
whatever its stamp (older than `tracker_timeout`: the safe stop), and inputs older than
`stale_periods` latch the safe stop. In process (`in_process`, kb_controller_side) it subscribes
to the robot's joint states and the tracker only: the filter hands it F̂, dF̂/dt (`take_force`)
and a fault (`filter_fault`, the safe stop), and it asks the reference for Fd of each period it
computes (`reference_at`).

A managed (lifecycle) node, as controllers are in ROS 2: configure builds the controller from
the parameters, activate starts force tracking; deactivate latches the safe stop (retract, then
hold) and the node goes on commanding it every period. The safe stop is latched for the run
(the process): cleanup drops the controller, but a new configure builds it already in the safe
stop, with the first reason; no transition or parameter returns it to tracking, and no reset is
offered (docs/SAFETY.md). `autostart` (default true) configures and activates at start.
"""
from __future__ import annotations

import functools
import sys
import time

import numpy as np
from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped, WrenchStamped
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from d2m2_description.model import JOINT_NAMES
from kb_common import msgs, node_main
from kb_common.diagnostics import ERROR, OK, NodeDiagnostics
from kb_common.graph_watch import watch_inputs
from kb_common.inbox import Inbox
from kb_common.lockstep import Readiness, Resender, unmatched
from kb_common.node_main import RuntimeFailure
from kb_common.params import declare
from kb_common.qos import LOOP_QOS, input_qos
from kb_common.realtime import Outputs
from kb_common.stamps import period_ns, seconds, to_ns
from kb_common import topics
from kb_force_control.cartesian import Measurement
from kb_force_control.config import (CONTROLLER_PARAMS, check_controller, guard_settings, make_controller,
                                     make_tissue_filter, safety_limits, tracking_gains)
from kb_force_control.laws import law_gains
from kb_force_control.tissue_estimator import HeldSampleClock

INPUTS = {  # the tracker's first (TRACKER): in real time it comes at its own rate, not each period
    "joints": (JointState, topics.JOINT_STATES),
    "tissue_pose": (PoseStamped, topics.TRACKER_POSE),  # the tracker's report, not the truth
    "tissue_twist": (TwistStamped, topics.TRACKER_TWIST),
    "tissue_accel": (AccelStamped, topics.TRACKER_ACCEL),
    "force": (WrenchStamped, topics.WRENCH_FILTERED),
    "force_rate": (WrenchStamped, topics.WRENCH_RATE),
    "fd": (WrenchStamped, topics.REFERENCE),
    "fd_rate": (WrenchStamped, topics.REFERENCE_RATE),
    "fd_accel": (WrenchStamped, topics.REFERENCE_ACCEL),
}
TRACKER = ("tissue_pose", "tissue_twist", "tissue_accel")
FROM_FILTER_AND_REFERENCE = ("force", "force_rate", "fd", "fd_rate", "fd_accel")  # in process: handed, not taken
IN_PROCESS_FORCE = ("force", f"{topics.WRENCH_FILTERED}, {topics.WRENCH_RATE}")  # (F̂, dF̂/dt) from the filter


@functools.lru_cache(maxsize=8)
def joint_order(names: tuple) -> np.ndarray:
    """The index in names of each of JOINT_NAMES (a driver may send them in any order)."""
    return np.array([names.index(n) for n in JOINT_NAMES])


def measurement(ns: int, m: dict, force, force_rate, reference: tuple, tissue_filter,
                clock: HeldSampleClock | None) -> Measurement:
    """The law's inputs of period ns; the tracker sample's capture time is its header stamp (real
    time: the driver's), or, by clock, the period's less the tracker's latency (lock-step, where the
    held report is stamped with its period)."""
    joints = m["joints"]
    order = joint_order(tuple(joints.name))
    p = msgs.vec(m["tissue_pose"].pose.position)
    now = seconds(ns)
    captured = seconds(to_ns(m["tissue_pose"].header.stamp)) if clock is None else clock.captured(p, now)
    tissue_p, tissue_v, tissue_a = tissue_filter.update(p, msgs.vec(m["tissue_twist"].twist.linear),
                                                        msgs.vec(m["tissue_accel"].accel.linear), captured, now)
    return Measurement(
        q=np.asarray(joints.position)[order], v=np.asarray(joints.velocity)[order],
        tissue_p=tissue_p, tissue_v=tissue_v, tissue_a=tissue_a,
        force=force, force_rate=force_rate, reference=reference)


class AdaptiveForceControllerNode(LifecycleNode):
    NODE_NAME = "adaptive_force_controller"

    def __init__(self, in_process: bool = False):
        super().__init__(self.NODE_NAME)
        self.params = declare(self, CONTROLLER_PARAMS, check_controller)
        self.in_process = in_process
        self.reference_at = None  # in process: the reference node's at(ns), set by kb_controller_side
        self.controller = None
        self.commanding = False  # active, or deactivated after being active (commanding the safe stop)
        self._version = self.params.version
        self.period = 1.0 / self.params["control_rate"]
        self.frame_id = self.params["frame_id"]
        self._pub_command = self.create_publisher(WrenchStamped, topics.WRENCH_COMMAND, LOOP_QOS)
        self._pub_theta = self.create_publisher(Float64MultiArray, topics.PARAMETER_ESTIMATES, LOOP_QOS)
        self._pub_u = self.create_publisher(AccelStamped, topics.CONTROL_INPUT, LOOP_QOS)
        self.introspection = Outputs((self._pub_u, self._pub_theta), always=not self.params["realtime"])
        self._held = None  # (stamp, inputs) of a period that came before the activation
        step_ns = period_ns(self.params["control_rate"])
        realtime = self.params["realtime"]
        subscribed = {n: v for n, v in INPUTS.items() if not (in_process and n in FROM_FILTER_AND_REFERENCE)}
        self._labels = {n: topic for n, (_, topic) in subscribed.items()}  # input -> its topic(s), for reasons
        if in_process:
            self._labels.update([IN_PROCESS_FORCE])
        synced = [n for n in self._labels if not (realtime and n in TRACKER)]
        self.inbox = Inbox(synced, self._on_inputs, self.frame_id, step_ns, {"joints": 10}, lockstep=not realtime)
        inboxes = dict.fromkeys(synced, self.inbox)
        self._tracker = None  # real time: (stamp, messages) of the newest tracker sample
        self._before_tracker = None  # real time: (stamp, inputs) of a period that came before any tracker sample
        if realtime:  # the newest sample of the tracker, whatever its stamp, is used every period
            inboxes.update(dict.fromkeys(TRACKER, Inbox(TRACKER, self._on_tracker, self.frame_id, step_ns,
                                                        lockstep=False, rejected=self.inbox.rejected)))
        self._last_valid = {}
        self.diagnostics = NodeDiagnostics(self, self._status, step_ns, self.inbox.rejected)
        for name, (msg_type, topic) in subscribed.items():
            msgs.subscribe(self, msg_type, topic, lambda msg, n=name: inboxes[n].offer(n, msg), input_qos(realtime),
                           self.inbox.rejected)
        self.readiness = Readiness(self, self.params["run_id"], lambda: self.commanding and not unmatched(self))
        self.resender = Resender(self, lambda: self.inbox.waiting_for() if self.commanding else None,
                                 enabled=not self.params["realtime"])
        self._last_complete_wall = None
        self._last_command_ns = -1
        self._reported_stop, self._reported_steps = False, 0
        self._latched = None  # (t, reason) of a safe stop before a cleanup: it holds for the run
        watch_inputs(self, [topic for _, topic in subscribed.values()], self.diagnostics, self._on_foreign)
        if self.params["realtime"]:  # twice per stale_periods: a stale input is seen within 1.5 times its limit
            self.create_timer(max(self.period, self.params["stale_periods"] * self.period / 2), self._watchdog)
        if self.params["autostart"]:
            self.trigger_configure()
            self.trigger_activate()

    def _watchdog(self):
        """Real time: inputs older than stale_periods latch the safe stop; the stop is then
        commanded from the newest robot state, stamped with the newest period seen."""
        if not self.commanding or self._last_complete_wall is None:
            return
        age = time.monotonic() - self._last_complete_wall
        if age <= self.params["stale_periods"] * self.period:
            return
        ns, held = self.inbox.sync.newest_pending()
        if ns is None or ns <= self._last_command_ns:
            return
        stale = [label for n, label in self._labels.items()
                 if n not in held and (n not in TRACKER or self._tracker_stale(ns))]
        self.controller.safety.trigger(seconds(ns), f"inputs older than {self.params['stale_periods']} periods: "
                                                    f"{', '.join(stale)}")
        m = dict(self._last_valid)
        m.update({n: msg for n, msg in self.inbox.sync.pending_messages(ns).items() if msg is not None})
        self._command(ns, m)

    def _on_tracker(self, ns: int, m: dict):
        """Real time: a tracker sample (its capture stamp); rejected ones are not kept."""
        if None not in m.values():
            self._tracker = (ns, m)
            held, self._before_tracker = self._before_tracker, None
            if held is not None:
                self._on_inputs(*held)

    def _tracker_stale(self, ns: int) -> bool:
        """Real time: whether the newest tracker sample is older than tracker_timeout at period ns."""
        return self._tracker is None or seconds(ns - self._tracker[0]) > self.params["tracker_timeout"]

    def _on_foreign(self, found):
        """A foreign publisher on an input: the safe stop, latched for the run (now, or at configure)."""
        self._latch(seconds(self.inbox.sync.last_ns) if self.inbox.sync.last_ns >= 0 else 0.0,
                    f"foreign publisher on {found.describe()}")

    def _latch(self, t: float, reason: str):
        if self.controller is not None:
            self.controller.safety.trigger(t, reason)
        self._latched = self._latched or (t, reason)

    def take_force(self, ns: int, f_hat, f_hat_dot):
        """In process: the filter's F̂, dF̂/dt of period ns (finite: the filter checked its state)."""
        self.inbox.put("force", (f_hat, f_hat_dot), ns)

    def filter_fault(self, ns: int, reason: str):
        """In process: the filter has stopped; the safe stop, latched for the run, is then
        commanded from the newest joint state by the watchdog (the filtered force goes stale)."""
        self._latch(seconds(ns), reason)

    def on_configure(self, state) -> TransitionCallbackReturn:
        self.controller = make_controller(self.params.values)
        self.tissue_filter = make_tissue_filter(self.params.values)
        self.clock = None if self.params["realtime"] else HeldSampleClock(self.params["estimator_latency"])
        self._version = self.params.version
        if self._latched is not None:
            t, reason = self._latched
            self.controller.safety.trigger(t, f"{reason} (latched for the run: a new configure does not clear it)")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state) -> TransitionCallbackReturn:
        self.commanding = True
        held, self._held = self._held, None
        if held is not None:  # the loop has waited for this period
            self._on_inputs(*held)
        return super().on_activate(state)

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        t = seconds(self.inbox.sync.last_ns) if self.inbox.sync.last_ns >= 0 else 0.0
        self.controller.safety.trigger(t, "controller deactivated (lifecycle)")
        self.diagnostics.publish()
        return super().on_deactivate(state)

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        safety = self.controller.safety
        if safety.stopped and self._latched is None:
            self._latched = (safety.stop_time, safety.reason)
        self.controller, self.commanding, self._reported_stop, self._reported_steps = None, False, False, 0
        return TransitionCallbackReturn.SUCCESS

    def _status(self):
        if self.controller is None:
            return OK, "unconfigured (lifecycle)", {}
        stopped, message, extra = self.controller.status()
        return (ERROR if stopped else OK), message, extra

    def _inputs(self, ns: int, m: dict) -> dict:
        """Rejected inputs (None) are replaced by their last valid message, and stop the controller."""
        for name, msg in m.items():
            if msg is None:
                self.controller.safety.trigger(seconds(ns), f"invalid message on {self._labels[name]}")
                m[name] = self._last_valid.get(name)
        self._last_valid.update(m)
        return m

    def _tracker_timeout(self, ns: int):
        age = seconds(ns - self._tracker[0])
        self.controller.safety.trigger(seconds(ns), f"tissue tracker {topics.TRACKER_POSE}: its newest sample is "
                                                    f"{age:.3f} s old, more than tracker_timeout "
                                                    f"{self.params['tracker_timeout']:g} s")

    def _apply_live_parameters(self):
        self._version = self.params.version
        self.controller.law.configure(law_gains(self.params.values))
        self.controller.tracking = tracking_gains(self.params.values)
        self.controller.safety.limits = safety_limits(self.params.values)
        self.controller.guard.settings = guard_settings(self.params.values)

    def _on_inputs(self, ns: int, m: dict):
        if not self.commanding:  # the inbox has moved on: keep the period for the activation
            self._held = (ns, m)
            return
        self.readiness.started()
        self.resender.done()
        if self.params.version != self._version:
            self._apply_live_parameters()
        if self.params["realtime"]:
            if self._tracker is None:  # no tracker sample yet: the period waits for the first
                self._before_tracker = (ns, m)
                return
            if self._tracker_stale(ns):  # never the case for a tracker that keeps its rate
                self._tracker_timeout(ns)
            m.update(self._tracker[1])
        m = self._inputs(ns, m)
        if None in m.values():
            return  # no valid message yet on some input: nothing safe to compute from
        self.diagnostics.tick(ns)
        self._last_complete_wall = time.monotonic()
        self._command(ns, m)

    def _command(self, ns: int, m: dict):
        cmd = self.controller.update(seconds(ns), measurement(ns, m, *self._force_and_reference(ns, m),
                                                              self.tissue_filter, self.clock), self.period)
        if not np.isfinite(cmd.wrench).all():  # even the safe stop failed: send nothing, end the node
            raise RuntimeFailure(f"no finite command at t = {seconds(ns):.3f} s, not even the safe stop's; "
                                 "nothing was sent")
        safety = self.controller.safety
        if safety.stopped and not self._reported_stop:
            self._reported_stop = True
            self.get_logger().error(f"safe stop: {safety.reason}")
            self.diagnostics.publish()  # now, not at the next 1 s tick
        guard = self.controller.guard
        if guard.steps_taken != self._reported_steps:  # each gain step on /diagnostics when it happens
            self._reported_steps = guard.steps_taken
            self.get_logger().warning(f"oscillation guard: {guard.summary()}")
            self.diagnostics.publish()
        self._last_command_ns = ns
        frame = self.frame_id
        outputs = [(self._pub_command, msgs.wrench(ns, frame, cmd.wrench[:3], cmd.wrench[3:]))]
        published = self.introspection.published()
        if self._pub_u in published:
            outputs.append((self._pub_u, msgs.accel(ns, frame, cmd.u_task[:3], (cmd.u_task[3], cmd.u_task[4], 0.0))))
        self.resender.publish(ns, outputs)  # θ̂ has no stamp: not re-sent, only the recorder takes it
        if self._pub_theta in published:
            self._pub_theta.publish(msgs.float64_array(cmd.theta_hat))

    def _force_and_reference(self, ns: int, m: dict) -> tuple:
        """(F̂, dF̂/dt, (Fd, Ḟd, F̈d)) of period ns: handed in process, else from their messages."""
        if self.in_process:
            return (*m["force"], self.reference_at(ns))
        return (msgs.vec(m["force"].wrench.force), msgs.vec(m["force_rate"].wrench.force),
                (m["fd"].wrench.force.z, m["fd_rate"].wrench.force.z, m["fd_accel"].wrench.force.z))


def main(args=None):
    sys.exit(node_main.run(AdaptiveForceControllerNode, args))


if __name__ == "__main__":
    main()
