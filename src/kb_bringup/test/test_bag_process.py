"""The bag written by a child process: every message in order, and clear errors when it cannot be."""
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from bag_io import custom_data, read_raw
from node_procs import ROOT, wait_for
from kb_bringup import bag_process
from kb_bringup.bag_process import BagError, BagProcess
from kb_common import msgs

pytestmark = pytest.mark.process

TOPICS = (("/test/wrench", "geometry_msgs/msg/WrenchStamped"), ("/test/theta", "std_msgs/msg/Float64MultiArray"))


def messages(n: int):
    for i in range(n):
        ns = i * 1_000_000
        yield "/test/wrench", ns, msgs.wrench(ns, "world", (0.1 * i, 0.0, -1.0), (0.0, 0.0, 0.0))
        yield "/test/theta", ns, msgs.float64_array((0.5, 1.0, float(i)))


def test_every_message_is_written_in_order_across_batches(tmp_path):
    n = bag_process.BATCH  # two messages a period: the run spans batches and ends on a partial one
    bag = BagProcess(tmp_path / "bag", TOPICS, {"kb.run": "engine: test\n"})
    for message in messages(n):
        bag.write(*message)
    bag.close()
    bag.close()  # idempotent
    for topic, _ in TOPICS:
        expected = [(ns, data) for t, ns, data in messages(n) if t == topic]
        assert read_raw(tmp_path / "bag", topic) == expected
    assert custom_data(tmp_path / "bag") == {"kb.run": {"engine": "test"}}


def test_with_expand_the_child_writes_the_messages_of_each_item(tmp_path):
    from kb_bringup import period_bag
    from kb_suite.suite import loop_topics
    width = sum(n for _, n in period_bag.ROW) + 2 * 5
    rows = [(i * 1_000_000, np.arange(i, i + width, dtype=float).tobytes()) for i in range(3)]
    args = ("world", ("j1", "j2", "j3", "j4", "j5"))
    bag = BagProcess(tmp_path / "bag", loop_topics(), {}, expand="kb_bringup.period_bag:period_messages",
                     expand_args=args)
    for row in rows:
        bag.write(*row)
    bag.close()
    for topic, _ in loop_topics():
        expected = [(ns, data) for row in rows for t, ns, data in period_bag.period_messages(*row, *args) if t == topic]
        assert len(expected) == 3 and read_raw(tmp_path / "bag", topic) == expected, topic


def test_an_expand_function_that_does_not_exist_is_refused_at_once(tmp_path):
    with pytest.raises(BagError, match="cannot open the bag .*no attribute 'nothing'"):
        BagProcess(tmp_path / "bag", TOPICS, {}, expand="kb_bringup.period_bag:nothing")


def test_a_bag_that_exists_is_refused_at_once(tmp_path):
    (tmp_path / "bag").mkdir()
    with pytest.raises(BagError, match=f"cannot open the bag {tmp_path / 'bag'}"):
        BagProcess(tmp_path / "bag", TOPICS, {})


def test_a_writer_process_that_dies_is_a_clear_error(tmp_path):
    bag = BagProcess(tmp_path / "bag", TOPICS, {})
    os.kill(bag.pid, signal.SIGKILL)
    with pytest.raises(BagError, match=r"the bag writer process died \(exit code -9\); the bag is incomplete"):
        for message in messages(bag_process.BATCH):  # the hand-over of a batch finds it gone
            bag.write(*message)
        bag.close()


PARENT = textwrap.dedent("""
    import os, signal, sys, time
    sys.path[:0] = [{test_dir!r}, {support_dir!r}, {root!r}]
    from test_bag_process import TOPICS, messages
    from kb_bringup import bag_process
    bag = bag_process.BagProcess({path!r}, TOPICS, {{}})
    written = list(messages(50))
    for message in written[:-1]:
        bag.write(*message)
    {handover}
    bag.write(*written[-1])
    print(bag.pid, flush=True)
    os.kill(os.getpid(), signal.SIGKILL)
""")


def ended(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] == "Z"  # exited, not yet reaped
    except FileNotFoundError:
        return True


@pytest.mark.parametrize("handover, kept", [
    ("bag.flush()", 99),  # flushed: the last message is still held by the parent when it dies
    ("time.sleep(2 * bag_process.FLUSH_S)", 100),  # the last write comes after FLUSH_S: all are handed over
])
def test_the_bag_is_closed_with_what_was_handed_over_when_its_parent_is_killed(tmp_path, handover, kept):
    script = PARENT.format(test_dir=os.path.dirname(__file__), support_dir=str(ROOT / "testing"), root=str(ROOT),
                           path=str(tmp_path / "bag"), handover=handover)
    parent = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert parent.returncode == -signal.SIGKILL, parent.stderr
    writer_pid = int(parent.stdout.split()[0])
    wait_for(lambda: ended(writer_pid), 30.0, "the writer process to end")
    assert (tmp_path / "bag" / "metadata.yaml").exists()
    assert sum(len(read_raw(tmp_path / "bag", topic)) for topic, _ in TOPICS) == kept
