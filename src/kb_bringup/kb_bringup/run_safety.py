"""What kb_run learns of a run's safety (docs/SECURITY.md): the foreign publishers on the loop's
topics, from its own watch of the graph and from the nodes' /diagnostics, and the robot guard's
stop, from the plant's."""
from __future__ import annotations

from kb_suite.suite import loop_topics
from kb_common.graph_watch import watch_inputs

PLANT = "d2m2_plant"


class RunSafety:
    def __init__(self, say):
        self.foreign: list[str] = []  # each described once (node name, GID, why), in the order seen
        self.guard_stop = None  # the plant's first "ROBOT GUARD STOP ..." status message
        self._say = say

    def watch(self, recorder):
        """Watch every loop topic's publishers from the recorder node (its spin thread runs the
        timer): the graph is asked only when a topic's matching changes (kb_common.graph_watch)."""
        watch_inputs(recorder, [t for t, _ in loop_topics()], on_foreign=lambda f: self._add(f.describe()))

    def on_status(self, status):
        """One DiagnosticStatus of /diagnostics."""
        for kv in status.values:
            if kv.key.startswith("foreign publisher"):
                self._add(kv.value)
        if status.name == PLANT and status.level == status.ERROR and self.guard_stop is None:
            self.guard_stop = next((kv.value for kv in status.values if kv.key == "guard"), status.message)
            self._say(f"{PLANT}: {self.guard_stop}")

    def _add(self, described: str):
        if described not in self.foreign:
            self.foreign.append(described)
            self._say(f"foreign publisher: {described}")
