"""tissue_sim: the beating-heart tissue point and its contact with the tool (tissue_sim.model).

On each period's /d2m2/ee_pose and /d2m2/ee_twist (stamp t) it publishes, stamped t: the true
tissue point (/tissue/pose, /tissue/twist, /tissue/accel), what the tissue tracker reports of it
(/tissue/tracker/pose, /twist, /accel: the controller's input), the true contact force
(/tissue/contact_wrench) and the force sensor's noisy reading (/force_sensor/wrench_raw).
"""
from __future__ import annotations

import sys

from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped, WrenchStamped
from rclpy.node import Node

from kb_common import msgs, node_main
from kb_common.diagnostics import OK, NodeDiagnostics
from kb_common.graph_watch import watch_inputs
from kb_common.inbox import Inbox
from kb_common.lockstep import Readiness, Resender, unmatched
from kb_common.params import declare
from kb_common.qos import LOOP_QOS, input_qos
from kb_common.stamps import period_ns, seconds
from kb_common import topics
from kb_tissue_sim.config import TISSUE_PARAMS, built, check_tissue, make_tissue


class TissueSimNode(Node):
    NODE_NAME = "tissue_sim"

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.params = declare(self, TISSUE_PARAMS, check_tissue)
        self.contact = built(make_tissue, self.params.values)
        self._version = self.params.version
        self.frame_id = self.params["frame_id"]
        pub = lambda t, topic: self.create_publisher(t, topic, LOOP_QOS)  # noqa: E731
        self._pub_pose = pub(PoseStamped, topics.TISSUE_POSE)
        self._pub_twist = pub(TwistStamped, topics.TISSUE_TWIST)
        self._pub_accel = pub(AccelStamped, topics.TISSUE_ACCEL)
        self._pub_contact = pub(WrenchStamped, topics.CONTACT_WRENCH)
        self._pub_raw = pub(WrenchStamped, topics.WRENCH_RAW)
        self._pub_tracked = (pub(PoseStamped, topics.TRACKER_POSE), pub(TwistStamped, topics.TRACKER_TWIST),
                             pub(AccelStamped, topics.TRACKER_ACCEL))
        step_ns = period_ns(self.params["control_rate"])
        self.inbox = Inbox(("pose", "twist"), self._on_tool, self.frame_id, step_ns, lockstep=not self.params["realtime"])
        self._last_valid = {}
        self.diagnostics = NodeDiagnostics(self, lambda: (OK, "in contact", {}), step_ns, self.inbox.rejected)
        for name, msg_class, topic in (("pose", PoseStamped, topics.EE_POSE), ("twist", TwistStamped, topics.EE_TWIST)):
            msgs.subscribe(self, msg_class, topic, lambda m, n=name: self.inbox.offer(n, m),
                           input_qos(self.params["realtime"]), self.inbox.rejected)
        self.readiness = Readiness(self, self.params["run_id"], lambda: not unmatched(self))
        self.resender = Resender(self, self.inbox.waiting_for, enabled=not self.params["realtime"])
        watch_inputs(self, (topics.EE_POSE, topics.EE_TWIST), self.diagnostics)  # reported; the plant and
        # the controller, which watch their own inputs, fail safe

    def _on_tool(self, ns: int, m: dict):
        m = {name: msg if msg is not None else self._last_valid.get(name) for name, msg in m.items()}
        if None in m.values():
            return  # no valid tool state yet: nothing to compute this period
        self._last_valid.update(m)
        self.readiness.started()
        self.resender.done()
        self.diagnostics.tick(ns)
        if self.params.version != self._version:  # live change: noise level
            self._version = self.params.version
            self.contact.noise_amplitude = self.params["noise_amplitude"]
        c = self.contact.update(seconds(ns), msgs.vec(m["pose"].pose.position), msgs.vec(m["twist"].twist.linear))
        frame = self.frame_id
        pose, twist, accel = self._pub_tracked  # the controller's view of the tissue, after the sensor
        self.resender.publish(ns, (
            (self._pub_raw, msgs.wrench(ns, frame, c.measured)),  # force_filter, on the critical path, first
            (pose, msgs.pose(ns, frame, c.tracked.position)),
            (twist, msgs.twist(ns, frame, c.tracked.velocity)),
            (accel, msgs.accel(ns, frame, c.tracked.acceleration)),
            (self._pub_contact, msgs.wrench(ns, frame, c.force)),
            (self._pub_pose, msgs.pose(ns, frame, c.tissue.position)),
            (self._pub_twist, msgs.twist(ns, frame, c.tissue.velocity)),
            (self._pub_accel, msgs.accel(ns, frame, c.tissue.acceleration))))


def main(args=None):
    sys.exit(node_main.run(TissueSimNode, args))


if __name__ == "__main__":
    main()
