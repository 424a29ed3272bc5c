"""The paper's figures (Fig. 4-9) and the fixed-vs-adaptive comparison, as PNG (matplotlib Agg)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .metrics import force_error, last_window_mask, true_theta  # noqa: E402
from .panels import legend_outside, theta_panel, u_panels  # noqa: E402
from .bag_data import BagData  # noqa: E402

DPI = 110
THETA_SYMBOLS = (r"$\hat\theta_1$", r"$\hat\theta_2$", r"$\hat\theta_3$")
THETA_UNITS = ("m/N", "m/(N·s)", "1/s")
WIDTH = 10.5  # in: the plot and, right of it, its legend

plt.rcParams.update({
    "axes.grid": True, "grid.alpha": 0.3, "font.size": 10, "axes.titlesize": 11,
    "legend.fontsize": 9, "figure.autolayout": False,
})


def run_label(data: BagData) -> str:
    """Short label of a run: its controller (fixed/adaptive) if recorded, else the bag name."""
    if data.run and data.run.get("controller"):
        return f"{data.run['controller']} ({data.name})"
    return data.name


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def _suptitle(fig: plt.Figure, text: str, data: BagData) -> None:
    fig.suptitle(f"{text} — {run_label(data)}", fontsize=12)


def last_window_phrase(spans: Sequence[tuple[str, float]], window_s: float) -> str:
    """What a plot of the last `window_s` of runs spanning `spans` ((name, s) pairs) shows.

    A run shorter than the window is drawn whole (see metrics.last_window_mask); the phrase says so
    instead of claiming a window the run does not have: "last 10 s of each run", "the whole run
    (1.99 s: shorter than the 10 s window)", "last 10 s of each run (the whole run for fixed: ...)".
    """
    each = " of each run" if len(spans) > 1 else ""
    short = [(name, span) for name, span in spans if span < window_s]
    if not short:
        return f"last {window_s:g} s{each}"
    if len(short) == len(spans):
        lengths = ", ".join(f"{span:.3g} s" for _, span in short)
        whole = "each whole run" if len(spans) > 1 else "the whole run"
        return f"{whole} ({lengths}: shorter than the {window_s:g} s window)"
    return (f"last {window_s:g} s{each} (the whole run for "
            + ", ".join(f"{name}: {span:.3g} s" for name, span in short) + ")")


def _span_s(stamp_ns: np.ndarray) -> float:
    return float((stamp_ns[-1] - stamp_ns[0]) * 1e-9) if len(stamp_ns) else 0.0


def fig4_tissue_motion(data: BagData, path: Path) -> Path | None:
    """Tissue point displacement from its first position, X/Y/Z in mm."""
    s = data.series.get("tissue_pose")
    if s is None:
        return None
    t = data.t("tissue_pose")
    fig, axes = plt.subplots(3, 1, figsize=(WIDTH, 6.5), sharex=True)
    for ax, name, col, color in zip(axes, "XYZ", ("px", "py", "pz"), ("C0", "C1", "C2")):
        d = (s.col(col) - s.col(col)[0]) * 1e3
        ax.plot(t, d, color=color, lw=1.0, label=f"tissue {name} − {name}(0)")
        ax.set_ylabel(f"{name} (mm)")
        legend_outside(ax)
    axes[-1].set_xlabel("time (s)")
    _suptitle(fig, f"Fig. 4 — tissue motion ({s.topic}, world frame, z up)", data)
    return _save(fig, path)


def fig5_desired_force(data: BagData, path: Path) -> Path:
    s = data.series["force_reference"]
    t = data.t("force_reference")
    fig, ax = plt.subplots(figsize=(WIDTH, 3.6))
    ax.plot(t, s.col("fz"), color="C3", lw=1.2, label=r"$F_d$ (force_reference force.z)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("force (N)")
    legend_outside(ax)
    _suptitle(fig, "Fig. 5 — desired force", data)
    return _save(fig, path)


def fig6_7_force_tracking(data: BagData, path: Path, band: float, window_s: float = 10.0) -> Path:
    """Desired vs actual force, force error, and the error zoomed on the last `window_s`."""
    fe = force_error(data)
    t, e = fe["t"], fe["e"]
    controller = (data.run or {}).get("controller")
    num = {"fixed": "Fig. 6", "adaptive": "Fig. 7"}.get(str(controller), "Fig. 6/7")
    fig, axes = plt.subplots(3, 1, figsize=(WIDTH, 8.5))
    ax = axes[0]
    ax.plot(t, fe["fd"], color="C3", lw=1.4, label=r"desired $F_d$")
    ax.plot(t, fe["fe"], color="C0", lw=1.0, ls="--", label=r"actual $F_e$ (true contact force)")
    ax.set_ylabel("force (N)")
    ax.set_xlabel("time (s)")
    ax.set_title("desired vs actual contact force (Z)")
    legend_outside(ax)
    ax = axes[1]
    ax.plot(t, e, color="C2", lw=1.0, label=r"$\Delta F = F_e - F_d$")
    ax.axhline(0, color="k", lw=0.6)
    ax.set_ylabel("force error (N)")
    ax.set_xlabel("time (s)")
    ax.set_title("force error")
    legend_outside(ax)
    ax = axes[2]
    last = last_window_mask(fe["stamp_ns"], window_s)
    ax.plot(t[last], e[last], color="C2", lw=1.0, label=r"$\Delta F$")
    ax.axhline(band, color="C7", lw=0.9, ls=":", label=f"band ±{band:g} N")
    ax.axhline(-band, color="C7", lw=0.9, ls=":")
    ax.set_ylabel("force error (N)")
    ax.set_xlabel("time (s)")
    ax.set_title("force error, zoom on the "
                 + last_window_phrase([(data.name, _span_s(fe["stamp_ns"]))], window_s)
                 .removeprefix("the "))
    legend_outside(ax)
    _suptitle(fig, f"{num} — force tracking", data)
    return _save(fig, path)


def fig8_parameter_estimates(data: BagData, path: Path) -> Path | None:
    """θ̂ each on its own scale (panels.theta_panel): the true θ as a reference line where it is in
    range, else the change from θ̂(0)."""
    if "parameter_estimates" not in data.series:
        return None
    _estimate_panels([data], path, f"Fig. 8 — parameter estimates — {run_label(data)}")
    return path


def fig9_control_input(data: BagData, path: Path) -> Path | None:
    s = data.series.get("control_input")
    if s is None:
        return None
    fig, axes = plt.subplots(3, 1, figsize=(WIDTH, 8.5))
    u_panels(axes, data.t("control_input"), -s.col("az"))
    _suptitle(fig, r"Fig. 9 — control input $u$ (along the inward normal: $-$linear.z)", data)
    return _save(fig, path)


def write_figures(data: BagData, out: Path, band: float, window_s: float = 10.0) -> dict[str, Path]:
    """Write all figures the bag allows (Fig. 6/7 zoomed on the last window_s); returns name -> path."""
    out.mkdir(parents=True, exist_ok=True)
    made = {
        "fig4": fig4_tissue_motion(data, out / "fig4_tissue_motion.png"),
        "fig5": fig5_desired_force(data, out / "fig5_desired_force.png"),
        "fig6_7": fig6_7_force_tracking(data, out / "fig6_7_force_tracking.png", band, window_s),
        "fig8": fig8_parameter_estimates(data, out / "fig8_parameter_estimates.png"),
        "fig9": fig9_control_input(data, out / "fig9_control_input.png"),
    }
    return {k: v for k, v in made.items() if v is not None}


def compare_error(runs: Sequence[BagData], path: Path, band: float, window_s: float = 10.0) -> Path:
    """Force errors of several runs on one time axis (whole run and last `window_s`)."""
    fig, axes = plt.subplots(2, 1, figsize=(WIDTH, 7))
    spans = []
    for i, data in enumerate(runs):
        fe = force_error(data)
        spans.append((data.controller_label, _span_s(fe["stamp_ns"])))
        axes[0].plot(fe["t"], fe["e"], color=f"C{i}", lw=1.0, label=run_label(data))
        last = last_window_mask(fe["stamp_ns"], window_s)
        axes[1].plot(fe["t"][last], fe["e"][last], color=f"C{i}", lw=1.0, label=run_label(data))
    axes[0].set_title(r"force error $\Delta F = F_e - F_d$")
    axes[1].set_title("force error, " + last_window_phrase(spans, window_s))
    for ax in axes:
        ax.axhline(0, color="k", lw=0.6)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("force error (N)")
    axes[1].axhline(band, color="C7", lw=0.9, ls=":", label=f"band ±{band:g} N")
    axes[1].axhline(-band, color="C7", lw=0.9, ls=":")
    for ax in axes:
        legend_outside(ax)
    fig.suptitle("Force error compared (Fig. 6 vs Fig. 7): "
                 + " vs ".join(d.controller_label for d in runs),
                 fontsize=12)
    return _save(fig, path)


def compare_estimates(runs: Sequence[BagData], path: Path) -> Path | None:
    """θ̂ of several runs on one time axis, each component on its own scale."""
    have = [d for d in runs if "parameter_estimates" in d.series]
    if not have:
        return None
    _estimate_panels(have, path, "Fig. 8 — parameter estimates, all runs")
    return path


def _estimate_panels(runs: Sequence[BagData], path: Path, title: str) -> None:
    k = max(d.series["parameter_estimates"].values.shape[1] for d in runs)
    fig, axes = plt.subplots(k, 1, figsize=(WIDTH, 2.3 * k + 0.6), sharex=True, squeeze=False)
    theta = next((true_theta(d.parameters) for d in runs if true_theta(d.parameters)), None)
    for i in range(k):
        curves = [(d.t("parameter_estimates"), d.series["parameter_estimates"].values[:, i], run_label(d),
                   (d.run or {}).get("controller")) for d in runs if d.series["parameter_estimates"].values.shape[1] > i]
        symbol = THETA_SYMBOLS[i] if i < 3 else rf"$\hat\theta_{i + 1}$"
        theta_panel(axes[i, 0], curves, theta[i] if theta is not None and i < len(theta) else None, symbol,
                    THETA_UNITS[i] if i < 3 else "")
        legend_outside(axes[i, 0])
    axes[-1, 0].set_xlabel("time (s)")
    note = "" if theta is not None else " (true values unknown: no tissue_sim parameters)"
    fig.suptitle(title + note, fontsize=12)
    _save(fig, path)


def image_stats(path: Path) -> dict[str, Any]:
    """Size and pixel variance of a PNG (used by the tests to check a figure is not blank)."""
    img = plt.imread(path)
    return {"bytes": Path(path).stat().st_size, "shape": img.shape, "variance": float(np.var(img))}
