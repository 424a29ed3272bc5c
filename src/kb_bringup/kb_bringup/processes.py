"""Node processes of a run: started with their arguments, watched, and ended by PID."""
from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import subprocess
import sys
from pathlib import Path

PR_SET_PDEATHSIG = 1
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def stop_signals(on_stop):
    """While inside: Ctrl-C and SIGTERM call on_stop(signum) instead of ending this process, so
    that the caller stops cleanly; the previous handlers afterwards."""
    previous = {s: signal.signal(s, lambda signum, _frame: on_stop(signum)) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def die_with_parent(signum: int = signal.SIGTERM):
    """In a child: get signum when the parent dies, so that no child outlives its run."""
    ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signum)


def executable(name: str) -> str:
    """A console script of the suite, beside this Python (the venv's bin/)."""
    path = Path(sys.executable).parent / name
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: is the suite installed (make venv)?")
    return str(path)


# A node's output goes to its log file line by line, as on a terminal (redirected, Python's stdout
# and rcutils' logging stream would be block-buffered: a log read during a run looked empty).
LINE_BUFFERED = {"PYTHONUNBUFFERED": "1", "RCUTILS_LOGGING_BUFFERED_STREAM": "1"}


class NodeProcess:
    def __init__(self, name: str, argv: list[str], log_path: Path, env: dict):
        self.name = name
        self.log_path = log_path
        self._log = open(log_path, "w", encoding="utf-8")
        self.proc = subprocess.Popen(argv, stdout=self._log, stderr=subprocess.STDOUT, env={**LINE_BUFFERED, **env},
                                     stdin=subprocess.DEVNULL, start_new_session=True,
                                     preexec_fn=die_with_parent)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def exit_code(self):
        """None while running, else the exit status."""
        return self.proc.poll()

    def last_error(self) -> str:
        """The last line the node printed that names an error (or its last line)."""
        self._log.flush()
        lines = [ln.strip() for ln in self.log_path.read_text(encoding="utf-8", errors="replace").splitlines()]
        lines = [ln for ln in lines if ln]
        errors = [ln for ln in lines if "error" in ln.lower()]
        return (errors or lines or ["(no output)"])[-1]

    def stop(self, timeout: float = 5.0) -> int:
        """SIGINT (a node's clean shutdown), then SIGKILL after timeout; returns the exit status."""
        if self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.kill(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self._log.close()
        return self.proc.returncode
