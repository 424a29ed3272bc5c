"""What kb_run learns of a run's safety (docs/SECURITY.md): the foreign publishers on the loop's
and the lock-step protocol's topics, from its own watch of the graph and from the nodes'
/diagnostics; forged protocol messages (kb_common.lockstep's tokens); squatters on the suite's
node names and services (graph_watch.NameWatch); and the robot guard's stop, from the plant's."""
from __future__ import annotations

from std_msgs.msg import Header

from kb_suite.suite import loop_topics
from kb_common.graph_watch import NameWatch, watch_inputs
from kb_common.lockstep import CONTROL_QOS, genuine_progress, genuine_request
from kb_common.topics import CONTROL_PUBLISHERS, READY, RECORDED, RESEND

PLANT = "d2m2_plant"


class RunSafety:
    def __init__(self, say):
        self.foreign: list[str] = []  # each described once (node name, GID, why), in the order seen
        self.squatters: list[str] = []  # a second holder of a suite node name or service
        self.guard_stop = None  # the plant's first "ROBOT GUARD STOP ..." status message
        self.names = None  # the NameWatch, once watching
        self._say = say

    def watch(self, recorder, names, services):
        """Watch every loop and control topic's publishers from the recorder node (its spin thread
        runs the timer: the graph is asked only when a topic's matching changes, kb_common.graph_watch),
        and the suite's node `names` and `services` for a second holder. The recorder already
        subscribes to the loop topics and /kb/ready; /kb/resend and /kb/recorded are checked here."""
        for topic, genuine in ((RESEND, genuine_request), (RECORDED, genuine_progress)):
            recorder.create_subscription(Header, topic, lambda m, t=topic, g=genuine: g(m) or self._forged(t),
                                         CONTROL_QOS)
        self.names = NameWatch(recorder, names, services, self._squatter)
        watch_inputs(recorder, [t for t, _ in loop_topics()] + [READY, RESEND, RECORDED],
                     on_foreign=lambda f: self._add(f.describe()), names=self.names)

    def on_status(self, status):
        """One DiagnosticStatus of /diagnostics."""
        for kv in status.values:
            if kv.key.startswith("foreign publisher"):
                self._add(kv.value)
        if status.name == PLANT and status.level == status.ERROR and self.guard_stop is None:
            self.guard_stop = next((kv.value for kv in status.values if kv.key == "guard"), status.message)
            self._say(f"{PLANT}: {self.guard_stop}")

    def _forged(self, topic: str):
        self._add(f"{topic}: a message without the run's token (only the run's own nodes "
                  f"{', '.join(CONTROL_PUBLISHERS[topic])} hold its secret)")

    def _squatter(self, described: str):
        self.squatters.append(described)
        self._say(f"squatter: {described}")

    def _add(self, described: str):
        if described not in self.foreign:
            self.foreign.append(described)
            self._say(f"foreign publisher: {described}")
