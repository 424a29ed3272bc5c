"""What the parameter studies (kb_sweep, kb_ablation) share: an engine run's outcome in numbers,
and runs spread over worker processes."""
from __future__ import annotations

import math
import signal
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

import numpy as np

from kb_bringup import engine

LAST_S = 10.0  # s, the window of the error figures (the whole run if it is shorter)
UNSTABLE_N = 100.0  # N, a contact force beyond this (or non-finite) marks the run unstable


@dataclass(frozen=True)
class Summary:
    """outcome: "ok", "unstable", "safe stop", "fault" (the filter ended the run) or "error" (the
    run raised: detail says what); the figures are nan where they do not apply."""
    outcome: str
    detail: str = ""
    rms_error: float = math.nan  # N, RMS of Fe − Fd over the last LAST_S
    peak_error: float = math.nan  # N, max |Fe − Fd| over the last LAST_S
    max_abs_f_e: float = math.nan  # N, over the run
    max_abs_u: float = math.nan  # m/s², the force law's u over the run
    theta_hat: tuple = (math.nan,) * 3  # at the end
    safe_stop_at: float = math.nan  # s


def summarize(trace: engine.Trace) -> Summary:
    if trace.t.size == 0:
        return Summary("fault", trace.fault)
    overall = dict(max_abs_f_e=float(np.abs(trace.f_e).max()), max_abs_u=float(np.abs(trace.u).max()),
                   theta_hat=tuple(float(x) for x in trace.theta_hat[-1]))
    if trace.fault:
        return Summary("fault", trace.fault, **overall)
    if trace.safe_stop_at is not None:
        return Summary("safe stop", trace.safe_stop_reason, safe_stop_at=trace.safe_stop_at, **overall)
    if not math.isfinite(overall["max_abs_f_e"]) or overall["max_abs_f_e"] > UNSTABLE_N:
        return Summary("unstable", f"max |Fe| {overall['max_abs_f_e']:.3g} N", **overall)
    err = trace.error[trace.t > trace.t[-1] - LAST_S]
    return Summary("ok", rms_error=float(np.sqrt(np.mean(err**2))), peak_error=float(np.abs(err).max()), **overall)


def summarize_run(values: dict, duration: float) -> tuple[Summary, float]:
    """One engine run's Summary and its wall time (s); what the run raises becomes the outcome
    "error" (in a worker process, a traceback would only end the study)."""
    t0 = time.monotonic()
    try:
        summary = summarize(engine.run(values, duration))
    except Exception as err:  # noqa: BLE001 - reported as the run's outcome, with its type
        summary = Summary("error", f"{type(err).__name__}: {err}")
    return summary, time.monotonic() - t0


POLL_S = 0.1  # s, how often spread looks for a Ctrl-C while it waits for runs


class WorkerDied(Exception):
    """A worker process ended without returning its run (killed, out of memory)."""


def _ignore_sigint():
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle


def spread(fn, tasks: dict, jobs: int):
    """Yield (key, fn(*args)) for each key: args of tasks, as each finishes, over `jobs` worker
    processes; a run is handed to a worker only when one is free. Ctrl-C (SIGINT, whenever it
    comes, even while the caller handles a result) starts no other run: those in progress finish
    and are yielded, then KeyboardInterrupt is raised. WorkerDied if a worker dies."""
    todo, stop = iter(tasks.items()), []
    previous = signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    try:
        with ProcessPoolExecutor(max_workers=jobs, initializer=_ignore_sigint) as pool:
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
    finally:
        signal.signal(signal.SIGINT, previous)
    if stop:
        raise KeyboardInterrupt
