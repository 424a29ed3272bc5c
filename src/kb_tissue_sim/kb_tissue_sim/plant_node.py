"""d2m2_plant: the simulated D2M2 and the sim-time master of the loop.

Publishes /clock, /d2m2/ee_pose, /d2m2/ee_twist and /d2m2/joint_states stamped t. In lock-step
(default) it advances one control period only once it holds /d2m2/wrench_command and
/tissue/contact_wrench stamped t. With `realtime` it advances on a wall-clock timer at the control
rate, as a real robot would, with the latest command it has (from the first command on: before it,
the robot waits for its controller); a period whose own command has not arrived, or whose tick
comes more than a period after its wall-clock time (the loop does not keep pace), is late, and the
plant counts such periods and the worst lateness (on /diagnostics). It also measures each period's
latency from the publication of its state to the arrival of its command (kb_common.latency): p50,
p99, p99.9 and the worst on its /diagnostics at the end of the run.
"""
from __future__ import annotations

import sys
import time

import numpy as np
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from sensor_msgs.msg import JointState

from d2m2_description.model import JOINT_NAMES
from kb_common import msgs, node_main
from kb_common.diagnostics import ERROR, OK, WARN, NodeDiagnostics
from kb_common.graph_watch import watch_inputs
from kb_common.inbox import Inbox
from kb_common.latency import CommandLatency, latency_values
from kb_common.lockstep import FIRST_PERIOD_TIMEOUT, ReadyNodes, RecorderProgress, Resender, unmatched
from kb_common.node_main import RuntimeFailure
from kb_common.params import declare
from kb_common.qos import LOOP_QOS
from kb_common.stamps import NS, period_ns, seconds
from kb_common.topics import CLOCK, CONTACT_WRENCH, EE_POSE, EE_TWIST, JOINT_STATES, WRENCH_COMMAND
from kb_tissue_sim.config import PLANT_PARAMS, built, check_plant, make_plant
from kb_tissue_sim.plant import tool_quaternion_xyzw

INPUTS = {"command": WRENCH_COMMAND, "contact": CONTACT_WRENCH}


class D2M2PlantNode(Node):
    NODE_NAME = "d2m2_plant"

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.params = declare(self, PLANT_PARAMS, check_plant)
        v = self.params.values
        self.plant = built(make_plant, v, "cannot place the robot: ")
        self.frame_id = v["frame_id"]
        self.period_ns = period_ns(v["control_rate"])
        self.t_ns = 0
        self.done = False
        self._started_wall = None
        self._pub_clock = self.create_publisher(Clock, CLOCK, LOOP_QOS)
        self._pub_pose = self.create_publisher(PoseStamped, EE_POSE, LOOP_QOS)
        self._pub_twist = self.create_publisher(TwistStamped, EE_TWIST, LOOP_QOS)
        self._pub_joints = self.create_publisher(JointState, JOINT_STATES, LOOP_QOS)
        self._last_valid = {"command": np.zeros(6), "contact": np.zeros(3)}
        self._latest_ns = {"command": -1, "contact": -1}
        self.held = self.late = 0
        self._ticker = None
        self._due_ns = None  # real time: the wall-clock time (monotonic ns) the next tick is due
        self.worst_late_ns = 0
        self.latency = CommandLatency()  # real time: state to command, per period
        if v["realtime"]:  # one inbox per input: each is used as it comes, no lock-step sync
            inboxes = {n: Inbox((n,), self._on_latest, self.frame_id, self.period_ns, lockstep=False) for n in INPUTS}
            shared = inboxes["command"].rejected
            inboxes["contact"].rejected = shared
            self.inbox = inboxes["command"]
            offer = lambda n, m: inboxes[n].offer(n, m)  # noqa: E731
        else:
            self.inbox = Inbox(INPUTS, self._on_inputs, self.frame_id, self.period_ns)
            offer = self.inbox.offer
        self.diagnostics = NodeDiagnostics(self, self._status, self.period_ns, self.inbox.rejected)
        for name, topic in INPUTS.items():
            msgs.subscribe(self, WrenchStamped, topic, lambda m, n=name: offer(n, m), LOOP_QOS, self.inbox.rejected)
        wanted = {n.strip() for n in v["wait_for_nodes"].split(",") if n.strip()}
        self.ready_nodes = ReadyNodes(self, v["run_id"], wanted)
        window = 0 if v["realtime"] else v["record_window"]  # a wall-clock robot cannot wait for its recorder
        self.progress = RecorderProgress(self, v["run_id"], window, self.period_ns, self._release)
        self._published_ns = None  # the period whose state was published last
        self.resender = Resender(self, self._waiting_for, enabled=not v["realtime"])
        watch_inputs(self, (WRENCH_COMMAND, CONTACT_WRENCH), self.diagnostics,
                     lambda found: self.plant.guard.trip(seconds(self.t_ns), f"foreign publisher on {found.describe()}"))
        self._gate = self.create_timer(0.01, self._try_start)
        self.create_timer(0.1, self._watchdog)

    def _try_start(self):
        """The loop starts once every node of wait_for_nodes has announced itself ready for this
        run and both inputs are matched (kb_common.lockstep)."""
        if self.ready_nodes.missing() or unmatched(self):
            return
        self._gate.cancel()
        self._gate = None
        mode = "real time (wall clock)" if self.params["realtime"] else "lock-step"
        self.get_logger().info(f"all nodes up, starting the loop at {1e9 / self.period_ns:g} Hz, {mode}")
        self._release()  # in real time, the wall-clock ticks start with the first command (_on_latest)

    def _status(self):
        state = "run complete" if self.done else ("stepping" if self._started_wall else
                                                  f"waiting for nodes: {', '.join(self.ready_nodes.missing())}")
        guard = self.plant.guard
        extra = {"inputs held": self.held, "late periods": self.late, "torque-saturated periods": self.plant.saturated,
                 "worst lateness (s)": f"{seconds(self.worst_late_ns):.6f}", "commands clipped": guard.clipped,
                 "guard": guard.summary()}
        if self.done and self.params["realtime"]:
            extra.update(latency_values(self.latency.summary()))
        forged = {"forged ready announcements": self.ready_nodes.forged,
                  "forged recorder progress": self.progress.forged}
        extra.update({k: n for k, n in forged.items() if n})
        if guard.stopped:
            return ERROR, f"{guard.summary()}; {state}", extra
        if self.held:
            return WARN, f"{state}; held the last valid input {self.held} time(s)", extra
        return OK, state, extra

    def _valid(self, name: str, msg) -> np.ndarray:
        """The wrench of msg, or the last valid one when msg was rejected (NaN, Inf)."""
        if msg is None:
            self.held += 1
            return self._last_valid[name]
        w = msg.wrench
        value = np.concatenate((msgs.vec(w.force), msgs.vec(w.torque)))[: self._last_valid[name].size]
        self._last_valid[name] = value
        return value

    def _on_latest(self, ns: int, m: dict):
        """Real time: keep the newest valid command and contact force as they come."""
        (name, msg), = m.items()
        self._valid(name, msg)
        self._latest_ns[name] = ns
        if name == "command":
            self.latency.arrived(ns, time.monotonic_ns())
            self._started_wall = time.monotonic()  # the watchdog: commands keep coming
            if self._ticker is None:  # the controller is up: from now on the wall clock paces the robot
                self._ticker = self.create_timer(self.period_ns / 1e9, self._tick)

    def _tick(self):
        """Real time: one period with the latest inputs, whatever their stamp. The period is late
        when its own command has not arrived, or when the tick itself comes more than a period
        after its wall-clock time (the loop does not keep pace: a timer skips missed periods)."""
        if self.done:
            return
        now = time.monotonic_ns()
        due = now if self._due_ns is None else self._due_ns  # the first tick sets the wall-clock schedule
        self._due_ns = due + self.period_ns
        behind = now - due
        lag = max(self.t_ns - self._latest_ns["command"], behind if behind > self.period_ns else 0)
        if lag > 0:
            self.late += 1
            self.worst_late_ns = max(self.worst_late_ns, lag)
        self.latency.tick(self.t_ns)
        self._advance(self._last_valid["command"], self._last_valid["contact"])

    def _on_inputs(self, ns: int, m: dict):
        if ns != self.t_ns or self.done:
            return
        self._advance(self._valid("command", m["command"]), self._valid("contact", m["contact"]))
        self._started_wall = time.monotonic()

    def _advance(self, wrench: np.ndarray, f_contact: np.ndarray):
        self.diagnostics.tick(self.t_ns)
        stopped = self.plant.guard.stopped
        self.plant.advance(wrench, f_contact)
        if self.plant.guard.stopped and not stopped:  # said at once, not at the next 1 s tick
            self.get_logger().error(self.plant.guard.summary())
            self.diagnostics.publish()
        self.t_ns += self.period_ns
        duration_ns = round(self.params["duration"] * NS)
        if duration_ns and self.t_ns >= duration_ns:
            self.done = True
            self.get_logger().info(f"run complete at t = {seconds(self.t_ns):.3f} s; late periods: {self.late}, "
                                   f"worst lateness {seconds(self.worst_late_ns):.6f} s")
            self.diagnostics.publish()
            return
        self._release()

    def _release(self):
        """Publish the current period's state, once the loop has started and the recorder is
        within its window (lock-step back-pressure: kb_common.lockstep)."""
        if self._gate is not None or self.done or self._published_ns == self.t_ns:
            return
        if not self.progress.allows(self.t_ns):
            return  # the recorder's next /kb/recorded calls this again
        self._published_ns = self.t_ns
        self._publish_state()
        if self.params["realtime"]:
            self.latency.captured(self.t_ns, time.monotonic_ns())

    def _publish_state(self):
        ns, frame = self.t_ns, self.frame_id
        tool, state = self.plant.tool, self.plant.state
        # the critical path first: tissue_sim waits for the pose and twist, the rest can follow
        self.resender.publish(ns, (
            (self._pub_pose, msgs.pose(ns, frame, tool.p, tool_quaternion_xyzw(tool.R))),
            (self._pub_twist, msgs.twist(ns, frame, tool.v_lin, tool.omega)),
            (self._pub_clock, msgs.clock(ns)),
            (self._pub_joints, msgs.joint_state(ns, frame, JOINT_NAMES, state.q, state.v))))
        self.resender.done()
        if self._started_wall is None:
            self._started_wall = time.monotonic()

    def _waiting_for(self) -> int | None:
        """Lock-step: the period whose command and contact force the plant waits for."""
        return None if self.done or self._published_ns != self.t_ns else self.t_ns

    def _watchdog(self):
        if self._started_wall is None or self.done:
            return
        waited = time.monotonic() - self._started_wall
        timeout = self.params["command_timeout"]
        if self.t_ns == 0:
            timeout = max(timeout, FIRST_PERIOD_TIMEOUT)
        if waited > timeout and self._published_ns != self.t_ns:
            raise RuntimeFailure(
                f"kb_recorder has recorded up to t = {seconds(self.progress.recorded_ns):.3f} s only, and the loop "
                f"waits for it at t = {seconds(self.t_ns):.3f} s (record_window {self.params['record_window']} "
                f"periods) since {waited:.1f} s (wall); the loop stopped")
        if waited > timeout:
            have = self.inbox.sync.pending(self.t_ns)
            missing = [INPUTS[n] for n in INPUTS if n not in have]
            raise RuntimeFailure(
                f"no {' and '.join(missing)} for t = {seconds(self.t_ns):.3f} s within {waited:.1f} s (wall); "
                "the loop stopped")


def main(args=None):
    sys.exit(node_main.run(D2M2PlantNode, args))


if __name__ == "__main__":
    main()
