"""A node process's real-time settings and a robot's command statistics (kb_common.realtime, .latency)."""
import gc
import os

import pytest

from kb_common import realtime
from kb_common.latency import CommandLatency, describe
from kb_common.spec import ConfigError

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("text, says", [("1,x", "not a comma-separated list of CPU numbers"),
                                        ("-1", "a CPU number is negative")])
def test_a_cpu_list_that_is_not_one_is_refused(text, says):
    with pytest.raises(ConfigError, match=says):
        realtime.cpus(text)


def test_a_cpu_the_machine_does_not_have_is_refused_with_what_it_has():
    missing = max(os.sched_getaffinity(0)) + 64
    with pytest.raises(ConfigError, match=f"cpu_affinity {missing}: .*this machine has CPUs"):
        realtime.apply(0, {missing})


def test_the_process_takes_the_highest_priority_and_every_cpu_its_nodes_ask_for():
    values = [{"rt_priority": 10, "cpu_affinity": "1"}, {"rt_priority": 40, "cpu_affinity": "0, 1"}, {"k": 1.0}]
    assert realtime.settings(values) == (40, {0, 1})


def test_the_collector_runs_between_periods_once_automatic_collection_is_off():
    try:
        gc.disable()
        junk = [[i] for i in range(gc.get_threshold()[0] + 10)]
        assert gc.get_count()[0] >= gc.get_threshold()[0]
        realtime.collect_between_periods()
        assert gc.get_count()[0] < gc.get_threshold()[0]
        del junk
    finally:
        gc.enable()


def test_a_period_is_missed_when_its_command_comes_after_the_next_tick():
    stats = CommandLatency()
    ms = 1_000_000
    for k in range(4):
        stats.captured(k * ms, 10 * k * ms)
    stats.arrived(0, 300_000)  # in time
    stats.tick(0)
    stats.tick(ms)  # the command of 1 ms has not come
    stats.arrived(ms, 25 * ms)  # late: counted in the latencies, the period stays missed
    stats.arrived(2 * ms, 20 * ms + 500_000)
    stats.tick(2 * ms)
    s = stats.summary()
    assert (s["periods"], s["missed"], s["commands"]) == (3, 1, 3)
    assert s["worst"] == pytest.approx(15.0) and s["p50"] == pytest.approx(0.5)
    assert "1 of 3 periods missed their command (66.67 % on time)" in describe(s)


@pytest.mark.parametrize("lockstep, accepted", [(True, False), (False, True)])
def test_a_stamp_off_the_period_grid_is_a_drivers_clock_in_real_time_only(lockstep, accepted):
    from kb_common import cdr
    from kb_common.cdr_decode import decode
    from kb_common.inbox import Inbox
    done = []
    inbox = Inbox(("raw",), lambda ns, m: done.append(ns), "world", 1_000_000, lockstep=lockstep)
    inbox.offer("raw", decode("geometry_msgs/msg/WrenchStamped", cdr.wrench(1_234_567, "world", (0.0, 0.0, 1.0))))
    assert (done == [1_234_567]) == accepted
    assert ("raw: stamp off the period grid" in inbox.rejected) == (not accepted)
