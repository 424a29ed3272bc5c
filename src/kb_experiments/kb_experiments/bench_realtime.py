"""kb_bench_realtime: the controller side against driver_emulator on the wall clock (docs/HARDWARE.md).

    kb_bench_realtime [--duration 60] [--composed] [--rt-priority 80 --emulator-cpu 0 --side-cpu 1] [--out DIR]

Starts the controller side (force_filter, force_reference, adaptive_force_controller as three
processes, or `kb_controller_side` with --composed) and driver_emulator, on the paper scenario in
real time, with a ROS_DOMAIN_ID of their own; waits for the emulator's run of `--duration` wall
seconds, prints its latency statistics, each process's CPU per period (user + system from /proc,
between the first command and the end, divided by the periods) and the force error over the last
10 s against the lock-step engine's run of the same scenario; ends every process by PID. DIR keeps
the emulator's bag and every process's log. No test asserts any of these numbers.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader

from kb_bringup.processes import executable
from kb_experiments.bench_pipeline import cpu_seconds, own_domain
from kb_force_control.config import make_reference
from kb_suite import engine
from kb_suite.scenario import make_plan
from kb_common import topics

SIDE = ("force_filter", "force_reference", "adaptive_force_controller")
LAST_S = 10.0  # s: the force error's window, at the end of the run


def overrides(args, bag: Path) -> str:
    """The run's parameter file: real time, the emulator's duration and bag, the process settings."""
    rt = lambda cpu: (f"    rt_priority: {args.rt_priority}\n" if args.rt_priority else "") + (  # noqa: E731
        f"    cpu_affinity: '{cpu}'\n" if cpu else "")
    text = (f"/**:\n  ros__parameters:\n    realtime: true\nd2m2_plant:\n  ros__parameters:\n"
            f"    duration: {args.duration}\n    bag: {bag}\n" + rt(args.emulator_cpu))
    for name in SIDE:
        text += f"{name}:\n  ros__parameters:\n    realtime: true\n" + rt(args.side_cpu)
    return text


def force_error(bag: Path) -> float:
    """RMS of Fe − Fd over the last LAST_S of an emulator bag (Fd of the paper's reference at each stamp)."""
    reference = make_reference(make_plan("paper").values["force_reference"])
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == topics.CONTACT_WRENCH]
        rows = [(ns / 1e9, reader.deserialize(raw, c.msgtype).wrench.force.z) for c, ns, raw in reader.messages(conns)]
    t, f_e = np.array(rows).T
    last = t >= t[-1] - LAST_S
    f_d = np.array([reference.sample(s)[0] for s in t[last]])
    return float(np.sqrt(np.mean((f_e[last] - f_d) ** 2)))


def lockstep_error(duration: float) -> float:
    trace = engine.run(make_plan("paper", duration=duration).values, duration)
    last = trace.t >= trace.t[-1] - LAST_S
    return float(np.sqrt(np.mean(trace.error[last] ** 2)))


def run(args, out: Path) -> int:
    env = {**own_domain(), "PYTHONUNBUFFERED": "1", "RCUTILS_LOGGING_BUFFERED_STREAM": "1"}
    params = out / "run.yaml"
    params.write_text(overrides(args, out / "bag"))
    ros_args = ["--ros-args", "--params-file", str(Path("config/paper.yaml").resolve()), "--params-file", str(params)]
    names = ("kb_controller_side",) if args.composed else SIDE
    side = {n: subprocess.Popen([executable(n), *ros_args], stdout=open(out / f"{n}.log", "w"),
                                stderr=subprocess.STDOUT, env=env) for n in names}
    emulator = subprocess.Popen([executable("driver_emulator"), *ros_args], stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, env=env, text=True)
    procs = {**side, "driver_emulator": emulator}
    first, last, lines = {}, {}, []
    try:
        for line in emulator.stdout:
            lines.append(line)
            if "first command" in line or "run complete" in line:
                (last if first else first).update({n: cpu_seconds(p.pid) for n, p in procs.items()})
        emulator.wait()
    finally:
        for p in side.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in side.values():
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
        (out / "driver_emulator.log").write_text("".join(lines))
    summary = [ln.strip() for ln in lines if ln.startswith("driver_emulator:")]
    if emulator.returncode != 0 or not summary or not last:
        print(f"kb_bench_realtime: error: the emulator exited {emulator.returncode}: {''.join(lines[-3:]).strip()}",
              file=sys.stderr)
        return 1
    periods = round(args.duration * 1000)
    print(summary[-1])
    for name in procs:
        print(f"CPU per period, {name}: {(last[name] - first[name]) / periods * 1e6:.0f} µs")
    rms, lock = force_error(out / "bag"), lockstep_error(args.duration)
    print(f"force error RMS over the last {LAST_S:g} s: {rms:.4f} N against {lock:.4f} N in lock-step "
          f"({(rms / lock - 1) * 100:+.0f} %)")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="kb_bench_realtime", description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=60.0, help="wall s of the emulator's run (default 60)")
    p.add_argument("--composed", action="store_true", help="the controller side as one process (kb_controller_side)")
    p.add_argument("--rt-priority", type=int, default=0, help="SCHED_FIFO priority of every process (0: none)")
    p.add_argument("--emulator-cpu", default="", help="the emulator's cpu_affinity, e.g. 0")
    p.add_argument("--side-cpu", default="", help="the controller side's cpu_affinity, e.g. 1")
    p.add_argument("--out", type=Path, help="keep the bag and the logs here (default: a temporary directory)")
    args = p.parse_args(argv)
    if args.duration < LAST_S + 1:
        p.error(f"--duration must be at least {LAST_S + 1:g} s (the force error is over the last {LAST_S:g} s)")
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        return run(args, args.out)
    with tempfile.TemporaryDirectory() as tmp:
        return run(args, Path(tmp))


if __name__ == "__main__":
    sys.exit(main())
