"""force_reference: the desired force Fd(t) (eq. 26) and its derivatives, on every /clock tick.

Publishes /force_reference (force.z = Fd), /force_reference/rate (Ḟd) and
/force_reference/accel (F̈d), WrenchStamped stamped with the clock's time. A surgeon's input
device can replace this node by publishing the same three topics. With `realtime` (against a
robot driver, docs/HARDWARE.md) there is no /clock: it ticks on the robot's /d2m2/joint_states,
reading only their stamp, and publishes Fd of that stamp. In process (`in_process`,
kb_controller_side) it has no input: the controller calls `at(ns)` for the period it computes,
and the three topics go out only for a recorder (kb_common.realtime.Outputs).
"""
from __future__ import annotations

import struct
import sys
from collections import Counter

from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from kb_common import msgs, node_main
from kb_common.cdr_decode import stamp_ns
from kb_common.diagnostics import OK, NodeDiagnostics
from kb_common.graph_watch import watch_inputs
from kb_common.params import declare
from kb_common.lockstep import Readiness, Resender, unmatched
from kb_common.qos import LOOP_QOS, input_qos
from kb_common.realtime import Outputs
from kb_common.stamps import seconds, to_ns
from kb_common.topics import CLOCK, JOINT_STATES, REFERENCE, REFERENCE_ACCEL, REFERENCE_RATE
from kb_force_control.config import REFERENCE_PARAMS, check_reference, make_reference


class ForceReferenceNode(Node):
    NODE_NAME = "force_reference"

    def __init__(self, in_process: bool = False):
        super().__init__(self.NODE_NAME)
        self.params = declare(self, REFERENCE_PARAMS, check_reference)
        self.reference = make_reference(self.params.values)
        self._version = self.params.version
        self.frame_id = self.params["frame_id"]
        pub = lambda topic: self.create_publisher(WrenchStamped, topic, LOOP_QOS)  # noqa: E731
        self._pubs = (pub(REFERENCE), pub(REFERENCE_RATE), pub(REFERENCE_ACCEL))
        self.outputs = Outputs(self._pubs, always=not (in_process and self.params["realtime"]))
        rejected = Counter()
        self.diagnostics = NodeDiagnostics(self, lambda: (OK, "publishing Fd, Ḟd, F̈d", {}), rejected=rejected)
        # in process no input: the controller asks for each period's Fd
        ticks = () if in_process else (JOINT_STATES,) if self.params["realtime"] else (CLOCK,)
        if ticks == (JOINT_STATES,):
            self.create_subscription(JointState, JOINT_STATES, lambda data: self._on_robot(data, rejected),
                                     input_qos(True), raw=True)
        elif ticks == (CLOCK,):
            msgs.subscribe(self, Clock, CLOCK, lambda msg: self._tick(to_ns(msg.clock)), LOOP_QOS, rejected)
        self.readiness = Readiness(self, self.params["run_id"], lambda: not unmatched(self))
        self._last_ns = None  # the last /clock stamp handled
        self._last = None  # (Fd, Ḟd, F̈d) of that stamp
        # it answers re-send requests; it never asks: whoever waits for Fd(t) asks for period t, and
        # the plant then sends /clock for t again
        self.resender = Resender(self, lambda: None, enabled=not self.params["realtime"])
        if ticks:
            watch_inputs(self, ticks, self.diagnostics)  # reported (Fd is bounded whatever the clock says)

    def _on_robot(self, data: bytes, rejected: Counter):
        """Real time: a joint state's stamp is the period's time (the rest is not read)."""
        try:
            ns = stamp_ns(data)
        except struct.error:
            rejected[f"{JOINT_STATES}: malformed message"] += 1
            return
        if self._last_ns is not None and ns <= self._last_ns:
            rejected[f"{JOINT_STATES}: stamp not newer than the last period"] += 1
            return
        self._tick(ns)

    def at(self, ns: int) -> tuple[float, float, float]:
        """In process: (Fd, Ḟd, F̈d) of period ns, for the controller of the same process."""
        self._tick(ns)
        return self._last

    def _tick(self, ns: int):
        if self.params.version != self._version:  # live change of Fd, from this period on
            self._version = self.params.version
            self.reference = make_reference(self.params.values)
        if ns == self._last_ns:  # a re-sent /clock (kb_common.lockstep)
            return
        self._last_ns = ns
        self._last = self.reference.sample(seconds(ns))
        self.readiness.started()
        self.resender.done()
        self.diagnostics.tick(ns)
        published = self.outputs.published()
        self.resender.publish(ns, [(pub, msgs.wrench(ns, self.frame_id, (0.0, 0.0, value)))
                                   for pub, value in zip(self._pubs, self._last) if pub in published])


def main(args=None):
    sys.exit(node_main.run(ForceReferenceNode, args))


if __name__ == "__main__":
    main()
