"""The layout of a kb_sweep CSV: what kb_sweep writes and kb_sweep_summary reads (no heavy imports)."""
from __future__ import annotations

import os
import sys

OUTCOMES = ("ok", "safe stop", "fault", "unstable", "error")  # study.Summary.outcome
LEADING = ("run", "scenario", "controller", "duration_s", "window_s")  # then the swept parameters
FIGURES = ("force_error_rms_window_N", "force_error_peak_window_N", "max_abs_f_e_N", "max_abs_u_m_s2",
           "theta_hat_1", "theta_hat_2", "theta_hat_3", "safe_stop_at_s")
SAMPLED = " (sampled)"  # the suffix of a --sample column's name: NODE.NAME (sampled)
TRAILING = ("outcome", "detail", *FIGURES, "wall_s")


def header(swept: list) -> list:
    return [*LEADING, *swept, *TRAILING]


def swept_of(columns: list) -> list:
    """The swept parameters of a kb_sweep header; ValueError if it is not one."""
    n = len(columns) - len(LEADING) - len(TRAILING)
    if n < 1 or tuple(columns[:len(LEADING)]) != LEADING or tuple(columns[len(columns) - len(TRAILING):]) != TRAILING:
        raise ValueError(f"not a kb_sweep CSV: its columns are {', '.join(columns) or 'none'}; kb_sweep writes "
                         f"{', '.join(LEADING)}, the swept parameters, {', '.join(TRAILING)}")
    return list(columns[len(LEADING):len(LEADING) + n])


def stdout_closed():
    """The reader of stdout went away (`| head`): send the rest to /dev/null, so that Python's
    flush at exit raises no second BrokenPipeError."""
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
