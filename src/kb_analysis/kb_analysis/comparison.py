"""The comparison report of several runs (kb_bag_analyze --compare): metrics side by side, the
parameters that differ, the shared-axis figures."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Sequence

from .bag_data import BagData
from .report import (FIGURE_CAPTIONS, KEY_METRICS, _key, _rel, _short_run_note, _table, metric_label,
                     recorded_of_planned, safe_stop_text)

# Left out of "parameters that differ": rclpy's own (every node declares them) and the runner's
# start-up plumbing (the plant waits for the nodes kb_run starts): they differ between engines,
# never in what a run computes.
INTERNAL_PARAMETERS = frozenset({"use_sim_time", "start_type_description_service", "wait_for_nodes"})


def write_comparison(runs: Sequence[BagData], metrics: Sequence[dict[str, Any]],
                     labels: Sequence[str], figures: dict[str, Path],
                     reports: Sequence[Path], out: Path) -> Path:
    """Write out/comparison.md: side-by-side metrics, differing parameters, shared-axis figures."""
    lines = ["# Comparison: " + " vs ".join(f"`{lab}`" for lab in labels), ""]
    for lab, d, rep in zip(labels, runs, reports):
        lines.append(f"- **{lab}**: `{d.path}` — [report]({_rel(rep, out)})")
    lines += ["", "## Metrics side by side", ""]
    rows = [["safe stop"] + [safe_stop_text(d, m) for d, m in zip(runs, metrics)]]
    for k, label, unit in KEY_METRICS:
        if any(_key(k, m) in m for m in metrics):
            label = metric_label(k, label, metrics[0], per_run=False)
            rows.append([label + (f" ({unit})" if unit else "")] + [m.get(_key(k, m)) for m in metrics])
    lines += _table(["metric"] + list(labels), rows)
    stopped = [f"`{lab}` up to its safe stop at t = {m['safe_stop']['at_s']:.3f} s"
               for lab, m in zip(labels, metrics) if m.get("safe_stop")]
    if stopped:
        lines += ["", "The force-tracking figures (force error RMS, peaks, band time) cover "
                  + ", ".join(stopped) + " only: after the stop the controller retracts on purpose."]
    for lab, m in zip(labels, metrics):
        lines += _short_run_note(lab, m)
        if m.get("ended_early"):
            lines += ["", f"`{lab}` ended early: {recorded_of_planned(m)}."]
    lines += ["", "## Figures", ""]
    for name, path in figures.items():
        cap = FIGURE_CAPTIONS.get(name, name)
        lines += [f"### {cap}", "", f"![{cap}]({_rel(path, out)})", ""]
    lines += ["## Parameters that differ between the runs", ""]
    diffs = _param_diffs(runs)
    if diffs:
        lines += _table(["parameter"] + list(labels), diffs)
    else:
        lines.append("None recorded (identical or not recorded).")
    missing = [lab for lab, d in zip(labels, runs) if d.parameters is None]
    if missing:
        lines += ["", "Parameters not recorded in: " + ", ".join(missing) + "."]
    lines.append("")
    path = out / "comparison.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def _param_diffs(runs: Sequence[BagData]) -> list[list[Any]]:
    flat: list[dict[str, Any]] = []
    for d in runs:
        f: dict[str, Any] = {}
        for k, v in (d.run or {}).items():
            f[f"kb.run/{k}"] = v
        for node, params in (d.parameters or {}).items():
            if isinstance(params, dict):
                for k, v in params.items():
                    if k not in INTERNAL_PARAMETERS:
                        f[f"{node}/{k}"] = v
        flat.append(f)
    keys = sorted(set().union(*flat)) if flat else []
    return [[k] + [f.get(k) for f in flat] for k in keys
            if len({json.dumps(f.get(k), sort_keys=True, default=str) for f in flat}) > 1]
