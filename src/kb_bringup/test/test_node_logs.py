"""A node's log file (kb_run's BAG/logs/NODE.log) fills line by line while the node runs."""
from __future__ import annotations

import sys

import pytest

from node_procs import wait_for
from kb_bringup.processes import NodeProcess

pytestmark = pytest.mark.process

CHILD = """
import sys, time
import rclpy
print("printed by the node", flush=False)
rclpy.init()
node = rclpy.create_node("kb_log_test")
node.get_logger().info("logged by the node")
while True:
    time.sleep(1)
"""


def test_a_running_nodes_prints_and_log_lines_reach_its_log_file(ros_env, tmp_path):
    log = tmp_path / "node.log"
    # rcutils logging on stdout: the stream that is block-buffered when redirected; and no
    # buffering setting from the caller's environment
    env = {k: v for k, v in ros_env.items() if k not in ("PYTHONUNBUFFERED", "RCUTILS_LOGGING_BUFFERED_STREAM")}
    proc = NodeProcess("child", [sys.executable, "-c", CHILD], log, dict(env, RCUTILS_LOGGING_USE_STDOUT="1"))
    try:
        wait_for(lambda: "logged by the node" in log.read_text() and "printed by the node" in log.read_text(), 60.0,
                 "both lines in the log while the node runs")
        assert proc.exit_code() is None
    finally:
        proc.stop()
