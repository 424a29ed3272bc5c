"""kb_sweep_summary --map X Y: heatmaps of a study's force error over two of its swept columns.

Each axis is binned: a numeric column into `bins` equal bins over its range, any other (a tissue
model, a profile) one bin per value. A cell's colour is the mean force error RMS over the window
(force_error_rms_window_N, N, logarithmic scale) of its ok runs; a cell without one is grey. Each
run that did not end ok is a marker at its own (x, y): a cross for unstable, a triangle for a
safe stop, a square for a fault or an error. One panel per controller, one PNG per map.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402

from kb_experiments.study_csv import SAMPLED  # noqa: E402

RMS = "force_error_rms_window_N"
MARKERS = {"unstable": ("x", "red"), "safe stop": ("^", "darkorange"), "fault": ("s", "black"),
           "error": ("s", "black")}


class MapError(Exception):
    """A map cannot be drawn; the message says why."""


def column_of(swept: list, name: str) -> str:
    """The swept column called name, or name (sampled); MapError otherwise."""
    for column in (name, name + SAMPLED):
        if column in swept:
            return column
    raise MapError(f"--map {name}: not a swept column of the study (swept: {', '.join(swept)})")


class Axis:
    """A column's bins: position(run value) -> coordinate, in bin units (bin i spans [i, i+1))."""

    def __init__(self, column: str, values: list, bins: int):
        self.column = column
        try:
            numbers = [float(v) for v in values]
        except ValueError:
            numbers = None
        if numbers is None or len(set(numbers)) <= bins:  # a bin per value, in the order of its number
            distinct = list(dict.fromkeys(values))
            self.values = distinct if numbers is None else sorted(distinct, key=float)
            self.labels = self.values if numbers is None else [f"{float(v):.4g}" for v in self.values]
            self.lo = self.width = None
            self.n = len(self.values)
        else:
            self.lo, hi = min(numbers), max(numbers)
            self.width = (hi - self.lo) / bins
            self.n = bins
            self.labels = [f"{self.lo + i * self.width:.3g}" for i in range(bins + 1)]

    def position(self, value: str) -> float:
        if self.width is None:
            return self.values.index(value) + 0.5
        return min((float(value) - self.lo) / self.width, self.n - 1e-9)

    def ticks(self, axis_setter, label_setter):
        if self.width is None:
            axis_setter(np.arange(self.n) + 0.5)
            label_setter(self.labels, rotation=30, fontsize=8)
        else:
            axis_setter(np.arange(self.n + 1))
            label_setter(self.labels, fontsize=8)


def cell_means(runs: list, x: Axis, y: Axis) -> np.ndarray:
    sums, counts = np.zeros((y.n, x.n)), np.zeros((y.n, x.n))
    for r in runs:
        if r["outcome"] == "ok":
            i, j = int(y.position(r[y.column])), int(x.position(r[x.column]))
            sums[i, j] += r[RMS]
            counts[i, j] += 1
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, sums / counts, np.nan)


def draw_map(runs: list, swept: list, x_name: str, y_name: str, out: Path, bins: int = 6) -> Path:
    """The PNG of the map of y_name against x_name (one panel per controller); MapError."""
    xc, yc = column_of(swept, x_name), column_of(swept, y_name)
    x, y = Axis(xc, [r[xc] for r in runs], bins), Axis(yc, [r[yc] for r in runs], bins)
    controllers = list(dict.fromkeys(r["controller"] for r in runs))
    errors = [r[RMS] for r in runs if r["outcome"] == "ok" and r[RMS] > 0]
    norm = LogNorm(min(errors), max(errors)) if errors else None
    fig, axes = plt.subplots(1, len(controllers), figsize=(5.2 * len(controllers) + 1.2, 4.6), squeeze=False)
    image = None
    for ax, controller in zip(axes[0], controllers):
        mine = [r for r in runs if r["controller"] == controller]
        cmap = plt.get_cmap("viridis").with_extremes(bad="lightgrey")
        image = ax.pcolormesh(np.arange(x.n + 1), np.arange(y.n + 1), cell_means(mine, x, y), cmap=cmap, norm=norm)
        _mark_failures(ax, mine, x, y)
        ax.set_title(f"{controller}: {len(mine)} runs, {sum(r['outcome'] == 'ok' for r in mine)} ok", fontsize=10)
        ax.set_xlabel(xc)
        ax.set_ylabel(yc)
        x.ticks(ax.set_xticks, ax.set_xticklabels)
        y.ticks(ax.set_yticks, ax.set_yticklabels)
    if image is not None and norm is not None:
        bar = fig.colorbar(image, ax=axes[0].tolist())
        bar.set_label(f"mean force error RMS over the last {runs[0]['window_s']} s of ok runs (N)")
    handles = [plt.Line2D([], [], ls="", marker=m, color=c, label=o) for o, (m, c) in MARKERS.items() if o != "error"]
    fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), fontsize=8, ncol=3,
               title="runs that did not end ok (fault: or error)", title_fontsize=8)
    path = out / f"map_{_file_part(x_name)}__{_file_part(y_name)}.png"
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def _mark_failures(ax, runs: list, x: Axis, y: Axis):
    """Each run not ok at its own place; categorical axes spread a cell's runs over the cell."""
    rng = np.random.default_rng(0)  # the same picture for the same study
    for outcome, (marker, colour) in MARKERS.items():
        points = [(x.position(r[x.column]), y.position(r[y.column])) for r in runs if r["outcome"] == outcome]
        if points:
            px, py = (np.array(p, float) for p in zip(*points))
            px += rng.uniform(-0.35, 0.35, px.size) if x.width is None else 0.0
            py += rng.uniform(-0.35, 0.35, py.size) if y.width is None else 0.0
            ax.scatter(px, py, marker=marker, c=colour, s=18, linewidths=1.0)


def _file_part(name: str) -> str:
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in name)

