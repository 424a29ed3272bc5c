"""Running summaries of a block's runs: what kb_experiments.study.summarize reads of a Trace, kept
as the runs go (no full traces: a block of 1000 runs of 30 s would hold 30 M periods).

The error figures cover the periods of the run's last `window` s, t > t_last − window, with
t_last the run's last period: only an ok run has error figures, and an ok run reaches the end
(a fault, a safe stop or an error ends it earlier and has none), so the window is known at start.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kb_common import runs


@dataclass(frozen=True)
class RunEnd:
    """One run's end, in engine.Trace's terms (study.summarize_end makes its Summary)."""
    periods: int  # periods recorded (0: the run faulted in its first)
    fault: str = ""  # as engine.run words it
    error: str = ""  # what the run raised ("Type: message"), or ""
    safe_stop_at: float | None = None  # s
    safe_stop_reason: str = ""
    guard_stop: str = ""
    max_abs_f_e: float = math.nan  # N
    max_abs_u: float = math.nan  # m/s²
    theta_hat: tuple = (math.nan,) * 3
    rms_error: float = math.nan  # N, over the window
    peak_error: float = math.nan  # N


class Running(runs.Runs):
    """Per-run accumulators over a leading run axis (keep(idx): kb_common.runs.Runs)."""

    def __init__(self, n: int, window_start: np.ndarray):
        self.window_start = np.asarray(window_start, float)  # s: periods with t > this are in the window
        self.periods = np.zeros(n, int)
        self.max_abs_f_e = np.full(n, -np.inf)
        self.max_abs_u = np.full(n, -np.inf)
        self.theta_hat = np.full((n, 3), np.nan)
        self.sum_sq = np.zeros(n)
        self.in_window = np.zeros(n, int)
        self.peak = np.full(n, -np.inf)

    def record(self, t: float, f_e, f_d, u, theta_hat):
        """One period of every run: true contact force, Fd (N), the law's u (m/s²), θ̂ (N, 3)."""
        self.periods += 1
        np.maximum(self.max_abs_f_e, np.abs(f_e), out=self.max_abs_f_e)  # NaN stays NaN, as ndarray.max
        np.maximum(self.max_abs_u, np.abs(u), out=self.max_abs_u)
        self.theta_hat[:] = theta_hat
        inside = t > self.window_start
        if inside.any():
            err = np.where(inside, f_e - f_d, 0.0)
            self.sum_sq += err * err
            self.in_window += inside
            np.maximum(self.peak, np.where(inside, np.abs(err), -np.inf), out=self.peak)

    def end(self, i: int, **how) -> RunEnd:
        """Run i's RunEnd; how: fault, error, safe_stop_at, safe_stop_reason, guard_stop."""
        if self.periods[i] == 0:
            return RunEnd(0, **how)
        n = self.in_window[i]
        return RunEnd(int(self.periods[i]), max_abs_f_e=float(self.max_abs_f_e[i]),
                      max_abs_u=float(self.max_abs_u[i]), theta_hat=tuple(float(x) for x in self.theta_hat[i]),
                      rms_error=float(np.sqrt(self.sum_sq[i] / n)) if n else math.nan,
                      peak_error=float(self.peak[i]) if n else math.nan, **how)
