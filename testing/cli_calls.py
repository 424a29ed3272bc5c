"""Calls of the kb_ros2cli tools and the console scripts from tests: side by side, and their results checked."""
from __future__ import annotations

import re
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from node_procs import BIN
from kb_common import topics

TOOLS = ("kb_node", "kb_topic", "kb_service", "kb_param", "kb_lifecycle", "kb_bag")


def parallel(procs, *argvs, timeout=90.0):
    """Run several tool calls at once (each argv starts with the tool); their CompletedProcess in
    order. Each call's cost is mostly discovery, not CPU."""
    started = [procs.start([BIN / argv[0], *argv[1:]]) for argv in argvs]
    results = []
    for proc in started:
        out, err = proc.communicate(timeout=timeout)
        results.append(subprocess.CompletedProcess(proc.args, proc.returncode, out, err))
    return results


def settled(procs, *checks, timeout=60.0):
    """Wait for the graph, not the clock: each check is (argv, done, what); its tool call is run again
    (side by side with the other checks') until done(its stdout) holds, and the test fails at the
    deadline naming what was not seen, with the last output. Their last CompletedProcess, in order."""
    deadline = time.monotonic() + timeout
    with ThreadPoolExecutor(len(checks)) as pool:
        polls = [pool.submit(_until, procs, argv, done, what, deadline, timeout) for argv, done, what in checks]
        return [poll.result() for poll in polls]


def _until(procs, argv, done, what, deadline, timeout):
    while True:
        result = parallel(procs, argv)[0]
        if result.returncode == 0 and done(result.stdout):
            return result
        if time.monotonic() > deadline:
            pytest.fail(f"{' '.join(argv)}: {what} not seen by the deadline ({timeout:g} s); last output:\n"
                        f"{result.stdout}{result.stderr}")
        time.sleep(0.5)


def start_controller(procs, *args, env=None):
    """Start the controller and wait until its parameter services answer (kb_param list); the
    process and the list's output."""
    proc = procs.start([BIN / "ros2run", "kb_force_control", topics.CONTROLLER, *args], env=env or procs.env)
    listing = procs.start([BIN / "kb_param", "list", topics.CONTROLLER, "--timeout", "20"], env=env or procs.env)
    out, err = listing.communicate(timeout=40)
    assert listing.returncode == 0 and proc.poll() is None, err
    return proc, out


def ok(result) -> str:
    assert result.returncode == 0, (result.args, result.stdout, result.stderr)
    assert "Traceback" not in result.stderr, result.stderr
    return result.stdout


def error(result, *fragments) -> str:
    """Exit 1 with one line `TOOL: error: ...` (DDS may add its own log lines on stderr)."""
    assert result.returncode == 1, (result.args, result.stdout, result.stderr)
    assert "Traceback" not in result.stderr, result.stderr
    ours = [line for line in result.stderr.splitlines() if line.startswith(tuple(t + ":" for t in TOOLS))]
    assert len(ours) == 1 and re.match(r"kb_\w+: error: ", ours[0]), result.stderr
    for fragment in fragments:
        assert fragment in ours[0], result.stderr
    return ours[0]


def refused(main, argv, capsys) -> str:
    """A console script's main(argv) exits 2 (argparse's refusal): its stderr."""
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    return capsys.readouterr().err
