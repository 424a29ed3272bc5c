"""The lock-step loop on a loaded machine: busy-loop processes beside it (started and ended by
PID), as a user's machine often is: the second of two runs in one process starts only when its own
nodes are ready (nodes of the first run must not satisfy the start), and two pipelines at once
lose no message in their recorders. Assertions are on completeness and values, never on speed."""
from __future__ import annotations

import sys

import numpy as np
import pytest

from bag_io import read_topics, stamp_ns
from node_procs import BIN, CONFIG, next_domain, stop

pytestmark = pytest.mark.process

BUSY = "while True: pass"
TWO_RUNS = """
import sys
from kb_bringup import run
codes = [run.main(["--duration", "0.3", "--bag", sys.argv[1] + "/first", "--quiet"]),
         run.main(["--duration", "0.3", "--controller", "fixed", "--bag", sys.argv[1] + "/second", "--quiet"])]
print("codes", codes)
sys.exit(max(codes))
"""


@pytest.fixture
def cpu_load(procs):
    """Four busy-loop processes on the 2 cores, ended by PID at teardown (procs.end_all)."""
    busy = [procs.start([sys.executable, "-c", BUSY]) for _ in range(4)]
    yield busy
    for proc in busy:
        stop(proc)


def contact_forces(bag) -> np.ndarray:
    msgs = read_topics(bag, ["/tissue/contact_wrench"])["/tissue/contact_wrench"]
    return np.array([(stamp_ns(m), m.wrench.force.z) for _, m in msgs])


def every_period(bag, periods: int):
    got = read_topics(bag)
    for topic in ("/clock", "/d2m2/wrench_command", "/force_sensor/wrench_filtered", "/tissue/contact_wrench"):
        assert len(got[topic]) == periods, topic


def test_two_runs_in_one_process_both_complete_under_load(procs, cpu_load, tmp_path):
    """What kb_demo does: kb_run's main twice in one process, one domain."""
    proc = procs.start([sys.executable, "-c", TWO_RUNS, str(tmp_path)])
    out, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, out + err
    assert "codes [0, 0]" in out
    for name in ("first", "second"):
        every_period(tmp_path / name, 300)


def test_two_pipelines_at_once_complete_with_the_same_forces(procs, cpu_load, tmp_path):
    runs = []
    for name in ("a", "b"):
        env = dict(procs.env, ROS_DOMAIN_ID=next_domain())
        runs.append(procs.start([BIN / "kb_run", "--duration", "0.5", "--bag", tmp_path / name, "--quiet",
                                 "--scenario", CONFIG / "paper.yaml"], env=env))
    for proc in runs:
        out, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, out + err
    every_period(tmp_path / "a", 500)
    np.testing.assert_array_equal(contact_forces(tmp_path / "a"), contact_forces(tmp_path / "b"))
