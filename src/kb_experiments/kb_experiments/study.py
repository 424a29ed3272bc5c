"""What the parameter studies (kb_sweep, kb_ablation) share: an engine run's outcome in numbers,
and runs spread over worker processes."""
from __future__ import annotations

import math
import multiprocessing
import os
import signal
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

import numpy as np

from kb_suite import batch_engine, engine
from kb_bringup.processes import STOP_SIGNALS, die_with_parent, stop_signals

LAST_S = 10.0  # s, the default window of the error figures (the whole run if it is shorter)
UNSTABLE_N = 100.0  # N, a contact force beyond this (or non-finite) marks the run unstable


@dataclass(frozen=True)
class Summary:
    """outcome: "ok", "unstable", "safe stop", "fault" (the filter ended the run) or "error" (the
    run raised: detail says what); the figures are nan where they do not apply."""
    outcome: str
    detail: str = ""
    rms_error: float = math.nan  # N, RMS of Fe − Fd over the run's last `window` s
    peak_error: float = math.nan  # N, max |Fe − Fd| over the same window
    max_abs_f_e: float = math.nan  # N, the true contact force over the run
    max_abs_u: float = math.nan  # m/s², the force law's u over the run
    theta_hat: tuple = (math.nan,) * 3  # at the end
    safe_stop_at: float = math.nan  # s


def summarize(trace: engine.Trace, window: float = LAST_S) -> Summary:
    if trace.t.size == 0:
        return Summary("fault", trace.fault)
    overall = dict(max_abs_f_e=float(np.abs(trace.f_e).max()), max_abs_u=float(np.abs(trace.u).max()),
                   theta_hat=tuple(float(x) for x in trace.theta_hat[-1]))

    def errors():
        err = trace.error[trace.t > trace.t[-1] - window]
        return dict(rms_error=float(np.sqrt(np.mean(err**2))), peak_error=float(np.abs(err).max()))
    return _judged(trace, overall, errors)


def summarize_end(end) -> Summary:
    """The Summary of a batched run's end (kb_suite.batch_summary.RunEnd), by summarize's rules."""
    if end.error:
        return Summary("error", end.error)
    if end.periods == 0:
        return Summary("fault", end.fault)
    overall = dict(max_abs_f_e=end.max_abs_f_e, max_abs_u=end.max_abs_u, theta_hat=end.theta_hat)
    return _judged(end, overall, lambda: dict(rms_error=end.rms_error, peak_error=end.peak_error))


def _judged(run, overall: dict, errors) -> Summary:
    """The outcome of a run that recorded periods (a Trace or a RunEnd): overall, its figures over
    the run; errors() those over the window (only an ok run has them)."""
    if run.fault:
        return Summary("fault", run.fault, **overall)
    if run.safe_stop_at is not None:
        return Summary("safe stop", run.safe_stop_reason, safe_stop_at=run.safe_stop_at, **overall)
    if run.guard_stop:  # the robot's own guard stopped it (kb_tissue_sim.robot_guard): not an ok run
        return Summary("safe stop", run.guard_stop, **overall)
    if not math.isfinite(overall["max_abs_f_e"]) or overall["max_abs_f_e"] > UNSTABLE_N:
        return Summary("unstable", f"max |Fe| {overall['max_abs_f_e']:.3g} N", **overall)
    return Summary("ok", **errors(), **overall)


def window_note(tool: str, duration: float, window: float = LAST_S) -> str | None:
    """What a study says when its runs are shorter than the error figures' window, or None."""
    if duration >= window:
        return None
    return (f"{tool}: note: runs of {duration:g} s are shorter than the {window:g} s window: the error figures "
            "cover the whole run, its start (Fe(0) = 0 against Fd(0)) included")


def summarize_run(values: dict, duration: float, window: float = LAST_S,
                  end_at_safe_stop: bool = False) -> tuple[Summary, float]:
    """One engine run's Summary and its wall time (s); what the run raises becomes the outcome
    "error" (in a worker process, a traceback would only end the study). end_at_safe_stop: the
    run ends at the period its safe stop latches, the controller's or the robot guard's (both
    latch for the run; its figures cover the run up to then)."""
    t0 = time.monotonic()
    try:
        loop = engine.Loop(values)
        until = (lambda: loop.controller.safety.stopped or loop.plant.guard.stopped) if end_at_safe_stop else None
        summary = summarize(engine.run(values, duration, until=until, loop=loop), window)
    except Exception as err:  # noqa: BLE001 - reported as the run's outcome, with its type
        summary = Summary("error", f"{type(err).__name__}: {err}")
    return summary, time.monotonic() - t0


ENGINES = ("batch", "inprocess")


MIN_BATCH = 10  # runs: a smaller block of one structure is faster run by run (docs/results/benchmarks-batch.md:
# a block of 10 about even with the single engine, a block of 1 ten times slower)


def _one_by_one(runs: list, positions: list, out: list):
    for i in positions:
        out[i] = summarize_run(*runs[i])


def summarize_block(runs: list, engine: str = "batch", min_batch: int = 1) -> list[tuple[Summary, float]]:
    """A block of runs, each the arguments of summarize_run (values, duration, window,
    end_at_safe_stop): their (Summary, wall s) in order (the unit of work a study hands to a worker
    process or a cluster's task). engine "inprocess": one run after the other; "batch": the runs of
    each structure advanced together (kb_suite.batch_engine), each run's wall its block's / N; a
    block whose batched twin raises (a vectorised step cannot end one run alone) is run again run
    by run, so each run still gets the single engine's outcome; so is a structure of fewer than
    min_batch runs (the same rows, sooner)."""
    if engine == "inprocess":
        return [summarize_run(*run) for run in runs]
    out = [None] * len(runs)
    for positions in batch_engine.blocks(runs, len(runs)):
        if len(positions) < min_batch:
            _one_by_one(runs, positions, out)
            continue
        t0 = time.monotonic()
        duration, end_at_safe_stop = runs[positions[0]][1], runs[positions[0]][3]
        try:
            ends = batch_engine.run_block([runs[i][0] for i in positions], duration, [runs[i][2] for i in positions],
                                          end_at_safe_stop)
        except Exception:  # noqa: BLE001 - a twin raised for the block (one run's singular matrix): run by run
            _one_by_one(runs, positions, out)
            continue
        wall = (time.monotonic() - t0) / len(positions)
        for i, end in zip(positions, ends):
            out[i] = (summarize_end(end), wall)
    return out


BLOCK = 1000  # runs: the largest block a worker advances at once by default (docs/STUDIES.md: its memory)


def block_sizes(block: int | None) -> tuple[int, int]:
    """kb_sweep's --block: (the largest block, the smallest block batched); a block size given is
    batched whatever its size (default: BLOCK, and a smaller structure's block run by run)."""
    return (BLOCK, MIN_BATCH) if block is None else (block, 1)


def spread_runs(tasks: dict, jobs: int, engine: str = "batch", block: int = BLOCK, min_batch: int = 1):
    """spread of summarize_run over tasks (key: summarize_run's arguments), yielding (key, (Summary,
    wall s)) as runs end; engine "batch": the runs of one structure in blocks of at most `block`
    (each structure in at least `jobs` blocks), each block one worker's task, its rows as it ends;
    min_batch: as for summarize_block."""
    if engine == "inprocess":
        yield from spread(summarize_run, tasks, jobs)
        return
    keys = list(tasks)
    groups = batch_engine.blocks([tasks[k] for k in keys], block, jobs)
    blocks = spread(summarize_block, {b: ([tasks[keys[i]] for i in g], engine, min_batch)
                                      for b, g in enumerate(groups)}, jobs)
    try:
        for b, results in blocks:
            for i, result in zip(groups[b], results):
                yield keys[i], result
    finally:
        blocks.close()  # a study that stops early lets the blocks in progress end


POLL_S = 0.1  # s, how often spread looks for a stop signal while it waits for runs


def cores() -> int:
    """The cores this process may run on (its CPU affinity set)."""
    return len(os.sched_getaffinity(0))


def capped_jobs(tool: str, jobs: int) -> int:
    """--jobs, at most the cores (each worker is a process busy on one; more only queue, and
    thousands forked at once overload the machine): said in one line on stderr when it caps."""
    if jobs <= cores():
        return jobs
    print(f"{tool}: --jobs {jobs} capped at {cores()}, the cores this process may run on", file=sys.stderr)
    return cores()


class WorkerDied(Exception):
    """A worker process ended without returning its run (killed, out of memory)."""


class Stopped(Exception):
    """A stop signal came before every run had ended (Ctrl-C: before every run had started); cut:
    the tasks in progress that SIGTERM or a second stop signal ended unfinished."""

    def __init__(self, signum: int, cut: int = 0):
        super().__init__(signal.Signals(signum).name)
        self.signum, self.cut = signum, cut


def _worker_init():
    """In a worker: the stop signals are the parent's to handle, and the worker ends with it."""
    for signum in STOP_SIGNALS:
        signal.signal(signum, signal.SIG_IGN)
    die_with_parent(signal.SIGKILL)


def _at_once(stop: list) -> bool:
    """Whether the stop signals received (spread's) end the runs in progress now: a SIGTERM, or a second signal."""
    return len(stop) > 1 or signal.SIGTERM in stop


def _cut(pool, workers, running: dict, signum: int):
    """End the pool's workers now (they ignore the stop signals) and raise Stopped naming how many tasks were cut."""
    pool.shutdown(wait=False, cancel_futures=True)
    for worker in workers():
        worker.kill()
    raise Stopped(signum, cut=len(running))


def spread(fn, tasks: dict, jobs: int):
    """Yield (key, fn(*args)) for each key: args of tasks, as each finishes, over `jobs` worker
    processes (never more than tasks); a run is handed to a worker only when one is free. A stop
    signal (whenever it comes, even while the caller handles a result) starts no other run.
    SIGTERM (a batch scheduler's, a system's shutdown) ends the workers at once, within POLL_S,
    after yielding every run already finished: Stopped. Ctrl-C lets the runs in progress finish
    and yields them, then raises Stopped if some runs never started; a second stop signal ends
    the workers at once (Stopped). WorkerDied if a worker dies."""
    todo, stop, others = iter(tasks.items()), [], set(multiprocessing.active_children())
    with stop_signals(stop.append):
        with ProcessPoolExecutor(max_workers=max(1, min(jobs, len(tasks))), initializer=_worker_init) as pool:
            running = {}

            def start_next():
                for key, args in todo:
                    running[pool.submit(fn, *args)] = key
                    return
            for _ in range(jobs):
                start_next()
            while running:
                done, _ = wait(running, timeout=POLL_S, return_when=FIRST_COMPLETED)
                for future in done:
                    key = running.pop(future)
                    try:
                        result = future.result()
                    except BrokenProcessPool as err:
                        raise WorkerDied(f"a worker process died during run {key} ({err})") from None
                    if not stop:
                        start_next()
                    yield key, result
                if running and _at_once(stop) and not any(f.done() for f in running):  # every finished run yielded
                    _cut(pool, lambda: set(multiprocessing.active_children()) - others, running, stop[0])
    if stop and next(todo, None) is not None:  # a run that never started
        raise Stopped(stop[0])


def ended(tool: str, err: Exception, progress: str) -> int:
    """Say why a study ended early (Stopped or WorkerDied, from spread), with how far it got
    (`progress`); its exit status: 128 + the signal, or 1."""
    if isinstance(err, Stopped):
        cut = f"; {err.cut} task(s) in progress ended unfinished" if err.cut else ""
        print(f"{tool}: stopped by {err}: {progress}{cut}", file=sys.stderr)
        return 128 + err.signum
    print(f"{tool}: error: {err}; {progress}", file=sys.stderr)
    return 1
