"""Starting and ending the processes of a test: real nodes and CLIs, each ended by PID.

Every test run (and every pytest-xdist worker of it) takes ROS domains from a range of its own, so
that two tests running at once never share a graph.
"""
from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "config"
DOMAINS = 100  # ROS_DOMAIN_ID 1..100


def _domain_range() -> tuple[int, int]:
    """(first, size) of this process's domains: a run's base (KB_TEST_DOMAIN_BASE, else drawn from the
    run: two test runs at once on one machine), split into disjoint blocks, one per xdist worker."""
    run = os.environ.get("PYTEST_XDIST_TESTRUNUID")
    seed = int(run[:8], 16) if run else os.getpid() * 7
    base = int(os.environ.get("KB_TEST_DOMAIN_BASE", seed % 60))
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    worker = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0")[2:])
    size = DOMAINS // workers
    return base + worker * size, size


_FIRST, _SIZE = _domain_range()
_taken = itertools.count()


def next_domain() -> str:
    return str(1 + (_FIRST + next(_taken) % _SIZE) % DOMAINS)


class Procs:
    """Processes a test started; all are ended by PID at teardown, even when the test fails."""

    def __init__(self, env):
        self.env = env
        self.started: list[subprocess.Popen] = []

    def start(self, argv, **kw) -> subprocess.Popen:
        proc = subprocess.Popen([str(a) for a in argv], env=kw.pop("env", self.env), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL, **kw)
        self.started.append(proc)
        return proc

    def node(self, executable, *args) -> subprocess.Popen:
        return self.start([BIN / executable, *args])

    def run(self, executable, *args, timeout=240.0) -> subprocess.CompletedProcess:
        """Run to the end; on timeout SIGINT (the runner then ends its own nodes), then fail."""
        proc = self.start([BIN / executable, *args])
        try:
            out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            stop(proc)
            out, err = proc.communicate()
            pytest.fail(f"{executable} did not end within {timeout} s:\n{out}\n{err}")
        return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)

    def end_all(self):
        for proc in self.started:
            stop(proc)


def stop(proc: subprocess.Popen, timeout: float = 10.0):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def wait_for(predicate, timeout: float, what: str, interval: float = 0.1):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    pytest.fail(f"timed out after {timeout} s waiting for {what}")


def children(pid: int) -> list:
    """PIDs of a process's children (e.g. a study's workers)."""
    return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
