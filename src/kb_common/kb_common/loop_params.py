"""Parameters every node of the lock-step loop declares alike (no rclpy import).

The control rate, the frame and the pacing are the loop's, not one node's: the simulator and
the controller side both read them from here (the controller side imports nothing of the
simulator). `run_id` ties a node to one run of kb_run (kb_common.lockstep).
"""
from __future__ import annotations

from kb_common.spec import Param
from kb_common.stamps import period_ns


def _whole_period(rate: float) -> str | None:
    try:
        period_ns(rate)
    except ValueError as err:
        return str(err)
    return None


CONTROL_RATE = Param("control_rate", 1000.0, "control rate, Hz (one lock-step period per command)",
                     10.0, 20000.0, read_only=True, validate=_whole_period)
FRAME_ID = Param("frame_id", "world", "frame of every pose, twist and wrench published", read_only=True)
REALTIME = Param("realtime", False, "pace the loop by the wall clock (plant: the latest command each period; "
                 "others: any newer period) instead of lock-step", read_only=True)
RUN_ID = Param("run_id", "", "the run this node belongs to: it announces itself ready on /kb/ready with it, and "
               "the plant starts the loop only for nodes of its own run_id (kb_run sets a new one per run; "
               "nodes of an earlier run still in the graph never count)", read_only=True)
