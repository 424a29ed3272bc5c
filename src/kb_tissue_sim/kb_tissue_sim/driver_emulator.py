"""driver_emulator: the simulated D2M2, its force sensor and the tissue tracker as real hardware
presents them (docs/HARDWARE.md), free-running on the wall clock at the control rate.

    driver_emulator --ros-args --params-file config/paper.yaml -p duration:=60.0 [-p bag:=PATH]

Two nodes in one process, named after the drivers they stand for, honouring only the driver
contract: `d2m2_plant`, the robot driver (publishes /d2m2/joint_states, takes
/d2m2/wrench_command), and `tissue_sim`, the force/torque sensor and the tissue tracker (publishes
/force_sensor/wrench_raw every period, /tissue/tracker/pose, twist and accel at the tracker's rate
and latency, stamped with each sample's capture time). Nothing else of the simulation is on the
graph: no /clock, no lock-step protocol, no ground truth. Parameters are those of d2m2_plant and
tissue_sim (their sections of a scenario file), and the emulator's own (`bag`, `start_timeout`).

Once every output is matched with a subscriber, it publishes the state of t = 0 and waits for the
first command (`start_timeout` s); then each tick of a wall-clock timer advances the plant one
period with the latest command it holds and the contact force, and publishes the new state, the
sensor reading and the tracker's delivered samples, all stamped with the new period's time (the
robot's clock, from 0). A period is missed when the command answering the previous state has
not arrived by the tick. Per period it measures the latency from the state's capture to its
command's arrival (kb_common.latency): counts on /diagnostics once a second; at the end (after
`duration` s, or at Ctrl-C) p50, p99, p99.9, the worst and the missed periods, logged, and with
`bag` a rosbag2 bag of the run (the true contact force and each period's latency).
"""
from __future__ import annotations

import sys
import time

import numpy as np
from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped, WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState

from d2m2_description.model import JOINT_NAMES
from kb_common import msgs, node_main
from kb_common.diagnostics import OK, WARN, NodeDiagnostics
from kb_common.inbox import Inbox
from kb_common.latency import CommandLatency, describe
from kb_common.node_main import RuntimeFailure
from kb_common import params
from kb_common.params import declare
from kb_common import realtime
from kb_common.qos import LOOP_QOS
from kb_common.spec import Param
from kb_common.stamps import NS, period_ns, seconds, to_ns
from kb_common import topics
from kb_tissue_sim.config import (PLANT_PARAMS, TISSUE_PARAMS, built, check_plant, check_tissue, make_plant,
                                  make_tissue)
from kb_tissue_sim.emulator_bag import write_bag

EMULATOR_PARAMS = PLANT_PARAMS + realtime.PROCESS_PARAMS + (
    Param("bag", "", "driver emulator: write the run's true contact force and command latencies to this new "
          "rosbag2 bag at the end; '': none", read_only=True),
    Param("start_timeout", 60.0, "driver emulator: s wall to wait for the outputs' subscribers and then for the "
          "first command", 0.1, 3600.0, read_only=True),
)


class SensorNode(Node):
    """The force/torque sensor and the tissue tracker (the tissue itself is simulated here too)."""

    NODE_NAME = "tissue_sim"

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.params = declare(self, TISSUE_PARAMS, check_tissue)
        self.contact = built(make_tissue, self.params.values)
        pub = lambda t, topic: self.create_publisher(t, topic, LOOP_QOS)  # noqa: E731
        self.pub_raw = pub(WrenchStamped, topics.WRENCH_RAW)
        self.pub_tracked = (pub(PoseStamped, topics.TRACKER_POSE), pub(TwistStamped, topics.TRACKER_TWIST),
                            pub(AccelStamped, topics.TRACKER_ACCEL))


class DriverEmulatorNode(Node):
    NODE_NAME = "d2m2_plant"

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.params = declare(self, EMULATOR_PARAMS, check_plant)
        v = self.params.values
        self.plant = built(make_plant, v, "cannot place the robot: ")
        self.sensor = SensorNode()
        self.companions = (self.sensor,)  # spun in the same wait set (kb_common.node_main)
        self.frame_id = v["frame_id"]
        self.period_ns = period_ns(v["control_rate"])
        self.t_ns = 0
        self.latency = CommandLatency()
        self._contact = None  # the ContactSample of the period t_ns
        self._command = np.zeros(6)
        self._command_ns = -1  # the stamp of the newest valid command
        self._last_command_wall = None
        self._tracker_ns = -1  # the capture stamp of the tracker sample published last
        self._started = time.monotonic()
        self.trace = []  # (stamp, true contact force Fe) of every period, for the bag
        self._ticker = None
        self.late_ticks, self.worst_tick_late_ns, self._due_ns = 0, 0, None
        self._pub_joints = self.create_publisher(JointState, topics.JOINT_STATES, LOOP_QOS)
        self.inbox = Inbox(("command",), self._on_command, self.frame_id, self.period_ns, lockstep=False)
        msgs.subscribe(self, WrenchStamped, topics.WRENCH_COMMAND, self._arrived, LOOP_QOS, self.inbox.rejected)
        self.diagnostics = NodeDiagnostics(self, self._status, self.period_ns, self.inbox.rejected)
        self._gate = self.create_timer(0.01, self._try_start)
        self.create_timer(0.1, self._watchdog)

    def _outputs_unmatched(self) -> list[str]:
        pubs = (self._pub_joints, self.sensor.pub_raw, *self.sensor.pub_tracked)
        return [p.topic_name for p in pubs if p.get_subscription_count() == 0]

    def _try_start(self):
        if self._outputs_unmatched() or not self.count_publishers(topics.WRENCH_COMMAND):
            return
        self._gate.cancel()
        self.get_logger().info("outputs matched: publishing the state of t = 0, waiting for the first command")
        self._capture_and_publish()

    def _arrived(self, msg):
        """A command on the wire: its arrival time first, then the inbox's checks."""
        wall = time.monotonic_ns()
        self.inbox.offer("command", msg)
        if self._command_ns == to_ns(msg.header.stamp):  # accepted as the newest valid command
            self.latency.arrived(self._command_ns, wall)

    def _on_command(self, ns: int, m: dict):
        msg = m["command"]
        if msg is None:  # NaN or Inf: the robot keeps its last valid command
            return
        w = msg.wrench
        self._command = np.array((w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z))
        self._command_ns = ns
        self._last_command_wall = time.monotonic()
        if self._ticker is None:  # the controller is up: from now on the wall clock paces the robot
            self.get_logger().info("first command: the wall clock paces the robot from now on")
            self._ticker = self.create_timer(self.period_ns / NS, self._tick)

    def _tick(self):
        now = time.monotonic_ns()
        due = now if self._due_ns is None else self._due_ns
        self._due_ns = due + self.period_ns
        if now - due > self.period_ns:  # the emulator itself fell behind the wall clock (once per fall)
            self.late_ticks += 1
            self.worst_tick_late_ns = max(self.worst_tick_late_ns, now - due)
            self._due_ns = now + self.period_ns
        self.latency.tick(self.t_ns)
        self.diagnostics.tick(self.t_ns)
        self.plant.advance(self._command, self._contact.force)
        self.t_ns += self.period_ns
        self._capture_and_publish()
        duration = self.params["duration"]
        if duration and self.t_ns >= round(duration * NS):
            self.finish()

    def _capture_and_publish(self):
        ns, frame, state = self.t_ns, self.frame_id, self.plant.state
        tool = self.plant.tool
        self._contact = c = self.sensor.contact.update(seconds(ns), tool.p, tool.v_lin)
        self.latency.captured(ns, time.monotonic_ns())
        self._pub_joints.publish(msgs.joint_state(ns, frame, JOINT_NAMES, state.q, state.v))
        self.sensor.pub_raw.publish(msgs.wrench(ns, frame, c.measured))
        tracker = self.sensor.contact.tracker
        if tracker.sample_ns != self._tracker_ns:  # a new sample delivered: stamped when it was captured
            self._tracker_ns = sample = tracker.sample_ns
            pose, twist, accel = self.sensor.pub_tracked
            pose.publish(msgs.pose(sample, frame, c.tracked.position))
            twist.publish(msgs.twist(sample, frame, c.tracked.velocity))
            accel.publish(msgs.accel(sample, frame, c.tracked.acceleration))
        self.trace.append((ns, c.force[2]))

    def _status(self):
        s = self.latency
        extra = {"missed periods": s.missed, "late ticks": self.late_ticks,
                 "worst tick lateness (s)": f"{seconds(self.worst_tick_late_ns):.6f}",
                 "guard": self.plant.guard.summary()}
        state = "waiting for the first command" if self._ticker is None else "ticking on the wall clock"
        return (WARN if s.missed else OK), f"{state}; {s.missed} of {s.periods} periods missed", extra

    def _watchdog(self):
        waited = time.monotonic() - (self._last_command_wall or self._started)
        limit = self.params["start_timeout"] if self._last_command_wall is None else self.params["command_timeout"]
        if waited > limit:
            what = "no first command" if self._last_command_wall is None else "no command"
            raise RuntimeFailure(f"{what} on {topics.WRENCH_COMMAND} within {limit:.1f} s (wall); the robot stops")

    def finish(self):
        """Report the statistics, write the bag, end the process (exit 0)."""
        summary = self.latency.summary()
        self.get_logger().info(f"run complete at t = {seconds(self.t_ns):.3f} s: {describe(summary)}; "
                               f"{self.late_ticks} late ticks of the emulator itself")
        print(f"driver_emulator: {describe(summary)}", flush=True)
        self.diagnostics.publish()
        if self.params["bag"]:
            write_bag(self.params["bag"], self.trace, self.latency, summary, self.frame_id)
        raise node_main.Finished()


def main(args=None):
    params.share_command_line(p.name for p in EMULATOR_PARAMS + TISSUE_PARAMS)  # -p names either node's
    sys.exit(node_main.run(DriverEmulatorNode, args))


if __name__ == "__main__":
    main()
