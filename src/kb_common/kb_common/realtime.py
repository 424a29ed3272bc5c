"""A node process's real-time settings: SCHED_FIFO priority and CPU affinity (parameters the user
may set), and the garbage collector kept out of the control loop (no rclpy import).

`prepare(nodes)` runs once the process's nodes are built: it applies the highest `rt_priority` and
the union of the `cpu_affinity` sets of its nodes, warms the logger's caller lookup, then collects
and freezes everything the start built (gc.freeze: a later collection never scans it again) and
turns automatic collection off. `collect_between_periods()`, called by the spin loop when it has
handled what was ready, then does what the automatic collector would have done, between two
periods instead of inside a callback. A setting the system refuses (no CAP_SYS_NICE or rtprio
limit, a CPU that does not exist) is a ConfigError naming it (docs/HARDWARE.md has the checklist).
`Outputs` holds the rule for the outputs only a recorder or a user reads: published every period
in lock-step, in real time only while they have a subscriber.
"""
from __future__ import annotations

import gc
import inspect
import os
import sys

from kb_common.spec import ConfigError, Param

RT_PRIORITY = Param("rt_priority", 0, "SCHED_FIFO priority of the node's process, 1-99; 0: the default scheduler "
                    "(needs CAP_SYS_NICE or an rtprio limit: docs/HARDWARE.md)", 0, 99, read_only=True)
CPU_AFFINITY = Param("cpu_affinity", "", "CPUs the node's process may run on, comma-separated (e.g. '1'); '': any",
                     read_only=True)
PROCESS_PARAMS = (RT_PRIORITY, CPU_AFFINITY)


def cpus(text: str) -> set[int]:
    """'0, 1' -> {0, 1}; ConfigError on anything else but ''."""
    try:
        found = {int(c) for c in text.split(",") if c.strip()}
    except ValueError:
        raise ConfigError(f"cpu_affinity '{text}': not a comma-separated list of CPU numbers") from None
    if any(c < 0 for c in found):
        raise ConfigError(f"cpu_affinity '{text}': a CPU number is negative")
    return found


def settings(param_values) -> tuple[int, set[int]]:
    """The process's priority and CPU set from its nodes' parameter values (those that have them)."""
    priority, allowed = 0, set()
    for v in param_values:
        if RT_PRIORITY.name in v:
            priority = max(priority, v[RT_PRIORITY.name])
            allowed |= cpus(v[CPU_AFFINITY.name])
    return priority, allowed


def _threads() -> list[int]:
    """The ids of this process's threads: DDS's own (discovery, the shared-memory and UDP
    listeners that deliver the messages) as well as Python's. Linux schedules each thread on its own."""
    return [int(tid) for tid in os.listdir("/proc/self/task")]


def apply(priority: int, allowed: set[int]):
    """Pin and prioritise every thread of the process (a thread started later inherits both)."""
    if allowed:
        try:
            for tid in _threads():
                os.sched_setaffinity(tid, allowed)
        except OSError as err:
            raise ConfigError(f"cpu_affinity {','.join(map(str, sorted(allowed)))}: {err.strerror} "
                              f"(this machine has CPUs {sorted(os.sched_getaffinity(0))})") from None
    if priority:
        try:
            for tid in _threads():
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
        except OSError as err:
            raise ConfigError(f"rt_priority {priority}: SCHED_FIFO refused ({err.strerror}); the process needs "
                              "CAP_SYS_NICE or an rtprio limit of at least that (docs/HARDWARE.md)") from None


def warm_caller_lookup():
    """rclpy's logger finds its caller's source line with inspect, whose first lookup in a process
    maps the file of every loaded module (60 ms of CPU on an idle 2-core EPYC, 0.4 s loaded): done
    at start, so that the first error logged in the loop (a safe stop) does not stall it."""
    inspect.getframeinfo(sys._getframe())


def prepare(nodes):
    """Once the nodes of this process are built: their real-time settings, the logger's caller
    lookup warmed, then the collector's freeze."""
    apply(*settings(n.params.values for n in nodes if hasattr(n, "params")))
    warm_caller_lookup()
    gc.collect()
    gc.freeze()
    gc.disable()


def collect_between_periods():
    """What the automatic collector would do now (its thresholds), while no callback is running."""
    if gc.isenabled():
        return
    g0, g1, g2 = gc.get_count()
    t0, t1, t2 = gc.get_threshold()
    if g0 < t0:
        return
    gc.collect(2 if g1 >= t1 and g2 >= t2 else 1 if g1 >= t1 else 0)



class Outputs:
    """The outputs of a node that only a recorder or a user reads (introspection, the topics
    between in-process nodes): `published()` gives those to publish this period, every one if
    `always` (lock-step: a recorder that matches late still gets every period), else those with
    a subscriber. The count is asked of DDS once every ASK_EVERY periods (about 5 µs a question on
    a loaded machine; kb_controller_side has seven such outputs): a subscriber gets the topic
    within ASK_EVERY periods of matching."""

    ASK_EVERY = 100

    def __init__(self, pubs, always: bool):
        self.pubs, self.always = tuple(pubs), always
        self._subscribed, self._countdown = (), 0

    def published(self) -> tuple:
        if self.always:
            return self.pubs
        self._countdown -= 1
        if self._countdown <= 0:
            self._countdown = self.ASK_EVERY
            self._subscribed = tuple(p for p in self.pubs if p.get_subscription_count() > 0)
        return self._subscribed
