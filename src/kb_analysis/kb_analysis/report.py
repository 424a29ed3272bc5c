"""Markdown reports: one per bag (figures, metrics, the scenario's parameters) and a comparison."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Sequence

from kb_common import topics
from .metrics import LAST_WINDOW_S, window_key
from .bag_data import SPECS_BY_ROLE, BagData

# Headline metrics: (key, label, unit)
KEY_METRICS: tuple[tuple[str, str, str], ...] = (
    ("duration_s", "recorded duration (aligned force samples)", "s"),
    ("planned_duration_s", "planned duration (kb.run)", "s"),
    ("ended_early", "ended early (recorded shorter than planned)", ""),
    ("tracking_window_end_s", "force-tracking metrics computed up to", "s"),
    ("force_error_rms_N", "force error RMS, whole run", "N"),
    ("force_error_rms_last10s_N", "force error RMS, last 10 s", "N"),
    ("force_error_peak_last10s_N", "force error peak |ΔF|, last 10 s", "N"),
    ("force_error_abs_max_N", "force error peak |ΔF|, whole run", "N"),
    ("force_error_band_time_s", "time after which |ΔF| stays within the band", "s"),
    ("force_error_band_N", "band", "N"),
    ("theta_hat_final", "θ̂ final [θ̂1, θ̂2, θ̂3]", "m/N, m/(N·s), 1/s"),
    ("theta_hat_min", "θ̂ minimum", ""),
    ("theta_hat_max", "θ̂ maximum", ""),
    ("theta_true", "true θ (from tissue_sim α, β, γ)", ""),
    ("control_input_abs_max", "max |u|", "m/s²"),
    ("control_period_s", "control period", "s"),
    ("loop_msgs_per_period_min", "messages per period (worst control-loop topic)", ""),
    ("loop_missed_periods_total", "missed periods (control-loop topics)", ""),
    ("loop_max_stamp_gap_s", "largest stamp gap (control-loop topics)", "s"),
    ("parameter_changes_count", "live parameter changes (/parameter_events)", ""),
    ("force_samples_matched", "force samples aligned by stamp", ""),
    ("contact_wrench_unmatched", "contact-force samples without a reference stamp", ""),
    ("force_reference_unmatched", "reference samples without a contact-force stamp", ""),
)

# Computed up to the safe stop when there is one (metrics.tracking_metrics); labelled so.
TRACKING_KEYS = frozenset({"force_error_rms_N", "force_error_rms_last10s_N",
                           "force_error_peak_last10s_N", "force_error_abs_max_N",
                           "force_error_band_time_s"})

MAX_CHANGES = 50

FIGURE_CAPTIONS = {
    "fig4": "Fig. 4 — tissue motion on X, Y, Z (displacement from the first sample)",
    "fig5": "Fig. 5 — desired force",
    "fig6_7": "Fig. 6/7 — desired vs actual force, force error, zoomed error",
    "fig8": "Fig. 8 — parameter estimates against their true values",
    "fig9": "Fig. 9 — control input u",
    "compare_error": "Fixed vs adaptive force error on one time axis",
    "compare_estimates": "Parameter estimates of all runs",
}


def fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    if isinstance(v, dict):
        return json.dumps(v, default=str)
    return str(v).replace("|", "\\|").replace("\n", " ")


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(fmt(c) if not isinstance(c, str) else c.replace("|", "\\|")
                              for c in r) + " |" for r in rows]
    return out


def _short_run_note(name: str, metrics: dict[str, Any]) -> list[str]:
    """A run shorter than the last-window: its "last 10 s" figures are of the whole run; say so."""
    window = metrics.get("last_window_s")
    if metrics.get("safe_stop"):
        tracked = metrics.get("tracking_duration_s")
        if tracked is None or window is None or tracked >= window:
            return []
        return ["", f"`{name}` up to its safe stop lasts {tracked:.3g} s, less than the "
                f"{window:g} s window: its \"last {window:g} s\" figures are of all of that."]
    duration = metrics.get("duration_s")
    if duration is None or window is None or duration >= window:
        return []
    return ["", f"`{name}` lasts {duration:.3g} s, less than the {window:g} s window: its "
            f"\"last {window:g} s\" figures are of the whole run."]


def metric_label(key: str, label: str, metrics: dict[str, Any], per_run: bool = True) -> str:
    """KEY_METRICS label with the actual window, and (per run) "up to the safe stop" if it cut."""
    window = metrics.get("last_window_s")
    if window is not None:
        span = metrics.get("tracking_duration_s" if metrics.get("safe_stop") else "duration_s")
        shorter = span is not None and span < window
        label = label.replace("last 10 s", f"whole run ({span:.3g} s: shorter than the {window:g} s window)"
                              if shorter and per_run else f"last {window:g} s")
    if per_run and metrics.get("safe_stop") and key in TRACKING_KEYS:
        label = label.replace("whole run", "up to the safe stop")
        if window is not None:
            label = label.replace(f"last {window:g} s", f"last {window:g} s before the safe stop")
        if "safe stop" not in label:
            label += " (up to the safe stop)"
    return label


def _key(key: str, metrics: dict[str, Any]) -> str:
    """A KEY_METRICS key as metrics.json names it for that run's window."""
    return window_key(key, metrics.get("last_window_s", LAST_WINDOW_S))


def safe_stop_text(data: BagData, metrics: dict[str, Any]) -> str:
    """The safe stop in a few words: when and why, none, or why it is not known."""
    stop = metrics.get("safe_stop")
    if stop:
        return f"at t = {stop['at_s']:.3f} s: {stop['reason']}"
    if metrics.get("diagnostics_recorded"):
        return "none"
    topic = data.roles.get("diagnostics", topics.DIAGNOSTICS)
    return (f"not known (`{topic}` not readable)" if topic in data.topics
            else f"not known (`{topic}` not recorded)")


def safety_line(metrics: dict[str, Any]) -> str:
    """Whether the run kept its safety limits, in one line (safety_findings)."""
    peak = (f"true contact force peak {fmt(metrics.get('contact_force_max'))} N at t = "
            f"{fmt(metrics.get('contact_force_max_at_s'))} s (force_limit {fmt(metrics.get('force_limit'))} N)")
    if metrics.get("safety_clean"):
        return (f"Safety: clean: {peak}; every command within the wrench limits; no foreign publisher or squatter "
                "reported on /diagnostics; no robot guard stop, no safe stop.")
    return f"**Safety: NOT CLEAN: {'; '.join(metrics.get('safety_problems') or [])}.** ({peak})"


def run_end_lines(metrics: dict[str, Any]) -> list[str]:
    """Bold lines for the top of a report: its safety, the run ended in the safe stop, or before its end."""
    lines: list[str] = [safety_line(metrics), ""] if "safety_clean" in metrics else []
    stop = metrics.get("safe_stop")
    if stop:
        end, tracked = metrics.get("tracking_window_end_s"), metrics.get("tracking_duration_s")
        if end is None or tracked is None:
            cover = "no force sample precedes it, so the force-tracking metrics are empty"
        else:
            cover = (f"the force-tracking metrics (force error RMS, mean and peak, last "
                     f"{metrics.get('last_window_s'):g} s, band time) cover t ∈ "
                     f"[{fmt(end - tracked)}, {fmt(end)}] s only, up to the stop: after it the "
                     "controller retracts on purpose")
        lines += [f"**The run ended in the controller's safe stop at t = {stop['at_s']:.3f} s: "
                  f"{fmt(stop['reason'])}.** In this report {cover}; the figures and the other "
                  f"metrics show the whole recording ({fmt(metrics.get('duration_s'))} s).", ""]
    if metrics.get("ended_early"):
        lines += [f"**The run ended early: {recorded_of_planned(metrics)}** (`kb.run` duration; the "
                  "run was stopped before its end, e.g. by Ctrl-C or a failed node).", ""]
    return lines


def recorded_of_planned(metrics: dict[str, Any]) -> str:
    return f"recorded {fmt(metrics.get('duration_s'))} s of the planned {fmt(metrics.get('planned_duration_s'))} s"


def _rel(path: Path, start: Path) -> str:
    return Path(os.path.relpath(path, start)).as_posix()


def parameters_section(data: BagData) -> list[str]:
    lines = ["## Scenario parameters (as recorded in the bag)", ""]
    if data.run is None:
        lines += ["Run options: **not recorded** (bag metadata has no `kb.run`).", ""]
    else:
        lines += ["Run options (`kb.run`):", ""]
        lines += _table(["option", "value"], [[k, v] for k, v in data.run.items()]) + [""]
    if data.parameters is None:
        lines += ["Node parameters: **not recorded** (bag metadata has no `kb.parameters`); "
                  "true θ and the control rate are then unknown (the period is taken from the "
                  "stamps' median spacing unless `--rate` is given).", ""]
    else:
        lines += ["Node parameters at start (`kb.parameters`):", ""]
        rows = []
        for node, params in data.parameters.items():
            if isinstance(params, dict):
                rows += [[str(node), str(k), v] for k, v in params.items()]
            else:
                rows.append([str(node), "", params])
        lines += _table(["node", "parameter", "value"], rows) + [""]
    if "parameter_events" in data.missing:
        lines += [f"Live parameter changes: not known (`{data.missing['parameter_events']}` "
                  "not recorded).", ""]
    elif not data.parameter_changes:
        lines += ["Live parameter changes: none during the run.", ""]
    else:
        shown = data.parameter_changes[:MAX_CHANGES]
        lines += [f"Live parameter changes during the run (`{data.roles['parameter_events']}`, "
                  f"{len(data.parameter_changes)} in all"
                  + (f", first {MAX_CHANGES} shown" if len(shown) < len(data.parameter_changes)
                     else "") + "):", ""]
        lines += _table(["time (s)", "node", "parameter", "new value"],
                        [[(ns - data.t0_ns) * 1e-9, node, name, val]
                         for ns, node, name, val in shown]) + [""]
    return lines


def topics_section(data: BagData) -> list[str]:
    used: dict[str, list[str]] = {}
    for role, topic in data.roles.items():
        used.setdefault(topic, []).append(role)
    rows = []
    for topic, (msgtype, count) in sorted(data.topics.items()):
        rows.append([f"`{topic}`", msgtype, count,
                     "; ".join(f"{r}: {SPECS_BY_ROLE[r].purpose}" for r in used.get(topic, []))])
    for role, topic in data.missing.items():
        if topic not in data.topics:
            rows.append([f"`{topic}`", SPECS_BY_ROLE[role].msgtype, "absent",
                         f"{role}: {SPECS_BY_ROLE[role].purpose}"])
    return ["## Topics", ""] + _table(["topic", "type", "messages", "used as"], rows) + [""]


def write_report(data: BagData, metrics: dict[str, Any], figures: dict[str, Path],
                 out: Path) -> Path:
    """Write out/report.md and return its path."""
    lines = [f"# Run report: `{data.name}`", ""]
    lines += run_end_lines(metrics)
    planned = metrics.get("planned_duration_s")
    lines += [f"- bag: `{data.path}` ({data.storage})",
              f"- duration (aligned force samples): {fmt(metrics.get('duration_s'))} s"
              + (f" of the planned {fmt(planned)} s" if planned is not None else "") + "; "
              f"time origin {data.t0_ns * 1e-9:.9g} s (earliest header stamp)",
              "- safe stop (controller status on "
              f"`{data.roles.get('diagnostics', '/diagnostics')}`): {safe_stop_text(data, metrics)}",
              f"- controller: {fmt((data.run or {}).get('controller'))}, "
              f"scenario: {fmt((data.run or {}).get('scenario'))}",
              f"- control period: {fmt(metrics.get('control_period_s'))} s "
              f"(from {metrics.get('control_period_source')})",
              "- force error ΔF = Fe − Fd, Fe = true contact force "
              f"(`{data.roles['contact_wrench']}` force.z), Fd = `{data.roles['force_reference']}` "
              "force.z, aligned by header stamp; u = −linear.z of "
              f"`{data.roles['control_input']}`", ""]
    lines += ["## Key metrics", ""]
    lines += _table(["metric", "value", "unit"],
                    [[metric_label(k, label, metrics), metrics.get(_key(k, metrics)), unit]
                     for k, label, unit in KEY_METRICS if _key(k, metrics) in metrics])
    lines += _short_run_note(data.name, metrics)
    lines += ["", "## Figures", ""]
    for name, path in figures.items():
        cap = FIGURE_CAPTIONS.get(name, name)
        lines += [f"### {cap}", "", f"![{cap}]({_rel(path, out)})", ""]
    skipped = [FIGURE_CAPTIONS[k] for k in ("fig4", "fig8", "fig9") if k not in figures]
    if skipped:
        lines += ["Not drawn (topic absent): " + "; ".join(skipped) + ".", ""]
    lines += parameters_section(data)
    lines += ["## All metrics (`metrics.json`)", ""]
    lines += _table(["key", "value"], [[f"`{k}`", v] for k, v in metrics.items()]) + [""]
    lines += topics_section(data)
    lines += ["## Notes", ""]
    notes = list(data.notes)
    if "parameter_estimates" in data.series:
        s = data.series["parameter_estimates"]
        notes.append(f"parameter estimates ({s.topic}) timing: {s.time_source}")
    lines += [f"- {n}" for n in notes] or ["- none"]
    lines.append("")
    path = out / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
