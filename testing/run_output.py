"""Reading a running kb_run's stdout from tests: the nodes it started, the loop under way."""
from __future__ import annotations

import time

from node_procs import wait_for


def started_pids(proc, count=5, timeout=60.0) -> dict:
    """Read `started NODE (pid N)` lines from a running kb_run's stdout."""
    pids = {}
    deadline = time.monotonic() + timeout
    while len(pids) < count and time.monotonic() < deadline:
        line = proc.stdout.readline()
        if "started" in line and "(pid" in line:
            name = line.split("started ")[1].split(" ")[0]
            pids[name] = int(line.split("(pid ")[1].rstrip(")\n"))
    return pids


def sim_time(line: str) -> float:
    return float(line.split("t =")[1].split("/")[0]) if "s sim" in line else -1.0


def wait_running(proc):
    """Until kb_run reports the loop past 0.1 s of sim time."""
    wait_for(lambda: sim_time(proc.stdout.readline()) > 0.1 or proc.poll() is not None, 90.0, "the loop to run")
