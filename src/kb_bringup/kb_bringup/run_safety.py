"""What kb_run learns of a run's safety (docs/SECURITY.md): the foreign publishers on the loop's
and the lock-step protocol's topics, from its own watch of the graph and from the nodes'
/diagnostics; forged protocol messages (kb_common.lockstep's tokens); squatters on the suite's
node names and services (graph_watch.NameWatch); and the robot guard's stop, from the plant's.
What kb_run finds itself goes into the bag as it finds it, as a status of its own on /diagnostics
(named RUNNER, level ERROR, "foreign publisher N" and "squatter N" values), which the analysis
reads: a run's record names every foreign publisher and squatter its runner saw."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import Header

from kb_suite.suite import loop_topics
from kb_common.graph_watch import NameWatch, watch_inputs
from kb_common.lockstep import CONTROL_QOS, genuine_progress, genuine_request
from kb_common.stamps import set_stamp
from kb_common.topics import (CONTROL_PUBLISHERS, DIAGNOSTICS, FOREIGN_KEY, HARDWARE_ID, READY, RECORDED, RESEND,
                              RUNNER, SQUATTER_KEY)

PLANT = "d2m2_plant"


class RunSafety:
    def __init__(self, say):
        self.foreign: list[str] = []  # each described once (node name, GID, why), in the order seen
        self.squatters: list[str] = []  # a second holder of a suite node name or service
        self.guard_stop = None  # the plant's first "ROBOT GUARD STOP ..." status message
        self.names = None  # the NameWatch, once watching
        self._say = say
        self._recorder = None  # the bag's, once watching

    def watch(self, recorder, names, services):
        """Watch every loop and control topic's publishers from the recorder node (its spin thread
        runs the timer: the graph is asked only when a topic's matching changes, kb_common.graph_watch),
        and the suite's node `names` and `services` for a second holder (`names.tick()`, kb_run's
        main thread). The recorder already
        subscribes to the loop topics and /kb/ready; /kb/resend and /kb/recorded are checked here."""
        self._recorder = recorder
        for topic, genuine in ((RESEND, genuine_request), (RECORDED, genuine_progress)):
            recorder.create_subscription(Header, topic, lambda m, t=topic, g=genuine: g(m) or self._forged(t),
                                         CONTROL_QOS)
        self.names = NameWatch(recorder, names, services, self._squatter)
        watch_inputs(recorder, [t for t, _ in loop_topics()] + [READY, RESEND, RECORDED],
                     on_foreign=lambda f: self._add(f.describe()))

    def on_status(self, status):
        """One DiagnosticStatus of /diagnostics."""
        for kv in status.values:
            if kv.key.startswith(FOREIGN_KEY):
                self._add(kv.value)
        if status.name == PLANT and status.level == status.ERROR and self.guard_stop is None:
            self.guard_stop = next((kv.value for kv in status.values if kv.key == "guard"), status.message)
            self._say(f"{PLANT}: {self.guard_stop}")

    def _forged(self, topic: str):
        self._add(f"{topic}: a message without the run's token (only the run's own nodes "
                  f"{', '.join(CONTROL_PUBLISHERS[topic])} hold its secret)")

    def _squatter(self, described: str):
        self.squatters.append(described)
        self._say(f"{SQUATTER_KEY}: {described}")
        self._record()

    def _add(self, described: str):
        if described not in self.foreign:
            self.foreign.append(described)
            self._say(f"{FOREIGN_KEY}: {described}")
            self._record()

    def _record(self):
        """Every finding so far into the bag, as RUNNER's status on /diagnostics."""
        if self._recorder is None:
            return
        found = [(f"{FOREIGN_KEY} {i + 1}", f) for i, f in enumerate(self.foreign)] + [
            (f"{SQUATTER_KEY} {i + 1}", s) for i, s in enumerate(self.squatters)]
        status = DiagnosticStatus(level=DiagnosticStatus.ERROR, name=RUNNER, hardware_id=HARDWARE_ID,
                                  message="; ".join(f"{key}: {text}" for key, text in found),
                                  values=[KeyValue(key=key, value=text) for key, text in found])
        array = DiagnosticArray(status=[status])
        set_stamp(array.header.stamp, self._recorder.latest_ns)
        self._recorder.note(DIAGNOSTICS, array)
