"""Metrics of a run: pure numpy functions, plus :func:`compute_metrics` for a whole bag.

Conventions (all times from header stamps, integer nanoseconds where exactness matters):

* Force error e = Fe - Fd, with Fe = /tissue/contact_wrench force.z and Fd = /force_reference
  force.z, taken at the stamps both topics share (intersection; the unmatched counts are reported).
* "Last W s": samples with stamp > last stamp - W (so at rate R exactly W*R samples).
* Band time: the earliest time after which |e| <= band holds for every later sample up to the end;
  ``None`` if the last sample is outside the band. Reported relative to the bag's time origin.
* Safe stop (from /diagnostics, see reading.py): the force-tracking metrics (error RMS, mean, peak,
  last window, band time) use only the samples stamped at or before the stop, since after it the
  controller retracts on purpose; ``tracking_window_end_s`` is the last sample they use. Without a
  stop they use the whole run.
* Ended early: the recorded span of the aligned force samples is shorter than the planned
  ``kb.run`` duration by more than two control periods (a complete run spans one period less).
* Loop timing of a topic with nominal period P: messages per period = count / (number of periods
  spanned, ``round((last - first) / P) + 1``); a gap g > 1.5 P between consecutive stamps counts as
  ``round(g / P) - 1`` missed periods; largest stamp gap in s.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .bag_data import BagData, find_node
from .safety_findings import CONTROLLER, PLANT, safety_metrics

LAST_WINDOW_S = 10.0
CONTROL_LOOP_ROLES = ("contact_wrench", "force_reference", "control_input", "wrench_command")


def align_by_stamp(stamp_a: np.ndarray, stamp_b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Indices (ia, ib) of the stamps common to a and b, and the common stamps (sorted).

    Duplicate stamps keep their first occurrence.
    """
    common, ia, ib = np.intersect1d(stamp_a, stamp_b, assume_unique=False, return_indices=True)
    return ia, ib, common


def rms(x: np.ndarray) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x))) if x.size else math.nan


def abs_max(x: np.ndarray) -> float | None:
    x = np.asarray(x, dtype=float)
    return float(np.max(np.abs(x))) if x.size else None


def last_window_mask(stamp_ns: np.ndarray, window_s: float = LAST_WINDOW_S) -> np.ndarray:
    """Samples whose stamp is strictly later than (last stamp - window)."""
    stamp_ns = np.asarray(stamp_ns, dtype=np.int64)
    if stamp_ns.size == 0:
        return np.zeros(0, dtype=bool)
    return stamp_ns > stamp_ns.max() - int(round(window_s * 1e9))


def band_entry_index(err: np.ndarray, band: float) -> int | None:
    """Index of the first sample from which |err| <= band holds until the end (None if never)."""
    out = np.abs(np.asarray(err, dtype=float)) > band
    out |= ~np.isfinite(err)
    if out.size == 0 or out[-1]:
        return None
    bad = np.flatnonzero(out)
    return 0 if bad.size == 0 else int(bad[-1]) + 1


def band_time(t: np.ndarray, err: np.ndarray, band: float) -> float | None:
    """Earliest time after which |err| stays <= band until the end (None if never)."""
    i = band_entry_index(err, band)
    return None if i is None else float(t[i])


def loop_timing(stamp_ns: np.ndarray, period_s: float) -> dict[str, float | int]:
    """Messages per period, missed periods and largest gap of a stream with nominal period."""
    s = np.sort(np.asarray(stamp_ns, dtype=np.int64))
    n = int(s.size)
    if n == 0 or not period_s > 0:
        return {"msgs_per_period": math.nan, "missed_periods": 0, "max_gap_s": math.nan}
    period_ns = period_s * 1e9
    spanned = int(round((s[-1] - s[0]) / period_ns)) + 1
    gaps = np.diff(s)
    big = gaps[gaps > 1.5 * period_ns]
    missed = int(np.sum(np.round(big / period_ns) - 1)) if big.size else 0
    return {
        "msgs_per_period": n / spanned,
        "missed_periods": missed,
        "max_gap_s": float(gaps.max() * 1e-9) if gaps.size else 0.0,
    }


def tracking_mask(stamp_ns: np.ndarray, stop_ns: int | None) -> np.ndarray:
    """Samples the force-tracking metrics use: all of them, or those stamped at or before the stop."""
    stamp_ns = np.asarray(stamp_ns, dtype=np.int64)
    if stop_ns is None:
        return np.ones(stamp_ns.shape, dtype=bool)
    return stamp_ns <= stop_ns


def planned_duration(run: dict[str, Any] | None) -> float | None:
    """The run's planned duration in s (``kb.run`` "duration"), None if absent or not a number > 0."""
    value = (run or {}).get("duration")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    value = float(value)
    return value if math.isfinite(value) and value > 0 else None


def ended_early(span_s: float, planned_s: float | None, period_s: float | None) -> bool | None:
    """Whether a run spanning `span_s` (first to last stamp) fell short of its plan.

    A complete run spans one period less than planned (its last stamp is one period before the
    end), so more than two periods short is early; without a known period, 1 % of the plan.
    """
    if planned_s is None:
        return None
    tolerance = 2 * period_s if period_s else 0.01 * planned_s
    return planned_s - span_s > tolerance


def window_key(key: str, window_s: float) -> str:
    """A last-window metric's name for the window used: force_error_rms_last10s_N (the default
    --window 10) is force_error_rms_last2.5s_N with --window 2.5."""
    return key.replace("last10s", f"last{window_s:g}s")


def tracking_metrics(t: np.ndarray, stamp_ns: np.ndarray, e: np.ndarray, band: float,
                     window_s: float) -> dict[str, Any]:
    """Force-error metrics of the aligned samples given (the whole run or up to the safe stop)."""
    last = last_window_mask(stamp_ns, window_s)
    return {
        "force_error_rms_N": rms(e),
        "force_error_abs_max_N": abs_max(e),
        "force_error_mean_N": float(np.mean(e)) if e.size else None,
        "last_window_s": float(window_s),
        window_key("force_error_rms_last10s_N", window_s): rms(e[last]),
        window_key("force_error_peak_last10s_N", window_s): abs_max(e[last]),
        "force_error_band_N": float(band),
        "force_error_band_time_s": band_time(t, e, band),
    }


def median_period(stamp_ns: np.ndarray) -> float | None:
    """Median spacing (s) of distinct stamps, or None."""
    s = np.unique(np.asarray(stamp_ns, dtype=np.int64))
    if s.size < 2:
        return None
    return float(np.median(np.diff(s)) * 1e-9)


def true_theta(parameters: dict | None) -> list[float] | None:
    """True [theta1, theta2, theta3] = [alpha/beta, 1/beta, gamma/beta] from tissue_sim."""
    node = find_node(parameters, "tissue_sim")
    if not node:
        return None
    try:
        alpha, beta, gamma = (float(node[k]) for k in ("alpha", "beta", "gamma"))
    except (KeyError, TypeError, ValueError):
        return None
    if beta == 0:
        return None
    return [alpha / beta, 1.0 / beta, gamma / beta]


def control_period(data: BagData, rate_override: float | None = None) -> tuple[float | None, str]:
    """Control period (s) and where it came from."""
    if rate_override:
        return 1.0 / rate_override, "--rate"
    node = find_node(data.parameters, "d2m2_plant")
    if node and node.get("control_rate"):
        try:
            return 1.0 / float(node["control_rate"]), "d2m2_plant.control_rate"
        except (TypeError, ValueError, ZeroDivisionError):
            pass
    for role in ("control_input", "contact_wrench", "force_reference"):
        if role in data.series:
            p = median_period(data.series[role].stamp_ns)
            if p:
                return p, f"median stamp spacing of {data.series[role].topic}"
    return None, "unknown"


def force_error(data: BagData) -> dict[str, Any]:
    """Aligned Fd, Fe and e = Fe - Fd with stamps, and the unmatched counts."""
    fe_s, fd_s = data.series["contact_wrench"], data.series["force_reference"]
    ia, ib, common = align_by_stamp(fe_s.stamp_ns, fd_s.stamp_ns)
    fe = fe_s.col("fz")[ia]
    fd = fd_s.col("fz")[ib]
    return {
        "stamp_ns": common,
        "t": (common - data.t0_ns) * 1e-9,
        "fe": fe,
        "fd": fd,
        "e": fe - fd,
        "unmatched_contact": int(len(fe_s) - common.size),
        "unmatched_reference": int(len(fd_s) - common.size),
    }


def _num(x: Any) -> Any:
    if isinstance(x, (np.floating, float)):
        return None if not math.isfinite(float(x)) else float(x)
    if isinstance(x, np.integer):
        return int(x)
    return x


def compute_metrics(data: BagData, band: float = 0.05, rate_override: float | None = None,
                    window_s: float = LAST_WINDOW_S) -> dict[str, Any]:
    """Flat dict of the bag's metrics (JSON-ready: NaN -> None)."""
    m: dict[str, Any] = {"bag": str(data.path), "storage": data.storage}
    if data.run:
        for k, v in data.run.items():
            if isinstance(v, (str, int, float, bool)) or v is None:
                m[f"run_{k}"] = v

    fe = force_error(data)
    e, t, st = fe["e"], fe["t"], fe["stamp_ns"]
    if e.size == 0:
        from .bag_data import BagError
        raise BagError(f"{data.path}: {data.roles['contact_wrench']} and "
                       f"{data.roles['force_reference']} share no header stamp; "
                       "cannot compute the force error")
    period, source = control_period(data, rate_override)
    stop = data.safe_stop
    m["duration_s"] = float((st[-1] - st[0]) * 1e-9)
    m["planned_duration_s"] = planned_duration(data.run)
    m["ended_early"] = ended_early(m["duration_s"], m["planned_duration_s"], period)
    m["diagnostics_recorded"] = "diagnostics" not in data.missing
    m["safe_stop"] = None if stop is None else {"at_s": float(stop.at_s), "reason": stop.reason}
    m.update(safety_metrics(data, find_node(data.parameters, CONTROLLER), find_node(data.parameters, PLANT)))
    m["force_samples_matched"] = int(e.size)
    m["contact_wrench_unmatched"] = fe["unmatched_contact"]
    m["force_reference_unmatched"] = fe["unmatched_reference"]
    keep = tracking_mask(st, None if stop is None else stop.stamp_ns)
    m["force_samples_tracked"] = int(keep.sum())
    m["tracking_window_end_s"] = float(t[keep][-1]) if keep.any() else None
    m["tracking_duration_s"] = float((st[keep][-1] - st[keep][0]) * 1e-9) if keep.any() else None
    m.update(tracking_metrics(t[keep], st[keep], e[keep], band, window_s))

    est = data.series.get("parameter_estimates")
    theta = true_theta(data.parameters)
    if est is not None:
        v = est.values
        m["theta_hat_final"] = [_num(x) for x in v[-1]]
        m["theta_hat_initial"] = [_num(x) for x in v[0]]
        m["theta_hat_min"] = [_num(x) for x in np.nanmin(v, axis=0)]
        m["theta_hat_max"] = [_num(x) for x in np.nanmax(v, axis=0)]
    else:
        m["theta_hat_final"] = None
    m["theta_true"] = theta

    ctrl = data.series.get("control_input")
    if ctrl is not None:
        u = -ctrl.col("az")
        m["control_input_abs_max"] = float(np.max(np.abs(u)))
        cl = last_window_mask(ctrl.stamp_ns, window_s)
        m[window_key("control_input_abs_max_last10s", window_s)] = float(np.max(np.abs(u[cl])))
        m["control_input_rms"] = rms(u)
    else:
        m["control_input_abs_max"] = None

    m["parameter_changes_count"] = (None if "parameter_events" in data.missing
                                    else len(data.parameter_changes))

    m["control_period_s"] = period
    m["control_period_source"] = source
    total_missed, worst_gap, worst_mpp = 0, 0.0, None
    for role, s in data.series.items():
        if period is None:
            break
        lt = loop_timing(s.stamp_ns, period)
        m[f"timing_{role}_msgs_per_period"] = _num(lt["msgs_per_period"])
        m[f"timing_{role}_missed_periods"] = lt["missed_periods"]
        m[f"timing_{role}_max_gap_s"] = _num(lt["max_gap_s"])
        if role in CONTROL_LOOP_ROLES:
            total_missed += lt["missed_periods"]
            worst_gap = max(worst_gap, lt["max_gap_s"])
            mpp = lt["msgs_per_period"]
            worst_mpp = mpp if worst_mpp is None else min(worst_mpp, mpp)
    if period is not None:
        m["loop_msgs_per_period_min"] = _num(worst_mpp)
        m["loop_missed_periods_total"] = total_missed
        m["loop_max_stamp_gap_s"] = _num(worst_gap)
    return {k: _num(v) for k, v in m.items()}
