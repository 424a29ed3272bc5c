"""Fixtures for tests that start real nodes: an own ROS_DOMAIN_ID each, every process ended by PID."""
from __future__ import annotations

import contextlib
import itertools
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parent
CONFIG = ROOT / "config"
# KB_TEST_DOMAIN_BASE: where this run's domains start (two test runs at once on one machine)
_domains = itertools.count(int(os.environ.get("KB_TEST_DOMAIN_BASE", (os.getpid() * 7) % 60)))


def next_domain() -> str:
    return str(1 + next(_domains) % 100)


@pytest.fixture
def ros_env(monkeypatch):
    """An environment with a domain of its own, localhost discovery; also set in os.environ."""
    domain = next_domain()
    monkeypatch.setenv("ROS_DOMAIN_ID", domain)
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return dict(os.environ)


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


@pytest.fixture
def procs(ros_env):
    p = Procs(ros_env)
    yield p
    p.end_all()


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


@pytest.fixture
def group_ended():
    """Call with a process-group leader's PID: the group (a tool and its workers, started with
    start_new_session) is ended at teardown, even when the test fails."""
    groups = []
    yield groups.append
    for pgid in groups:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(pgid, signal.SIGKILL)
