"""Panels that need more than a plot call: θ̂ on a scale that shows its movement (Fig. 8), u with a
smoothed overlay and a zoom (Fig. 9), and legends kept off the data."""

from __future__ import annotations

from typing import Sequence

import numpy as np

# A run's line style by controller: the fixed run's constant θ̂ (L = 0) dashed and wide beneath the
# adaptive one, so that neither hides the other.
STYLES = {"fixed": dict(color="C1", ls="--", lw=2.2, zorder=2), "adaptive": dict(color="C0", ls="-", lw=1.0, zorder=3)}
SMOOTH_S = 0.1  # s: moving-average window of u's overlay (the sensor noise through the filtered rate
                # makes u a ±4 m/s² band at 1 kHz; its shape shows at 10 Hz)
ZOOM_S = 2.0  # s: Fig. 9's zoom, the last ZOOM_S of the run


def legend_outside(ax, **kw) -> None:
    """The legend right of the axes, never over the data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8, **kw)


def style(controller, j: int) -> dict:
    return STYLES.get(str(controller), dict(color=f"C{j + 2}", ls="-", lw=1.0, zorder=3))


def theta_panel(ax, curves: Sequence[tuple], true, symbol: str, unit: str) -> None:
    """One θ̂ component of several runs. curves: (t, values, label, controller) each. On the
    values' own range, with the true value as a reference line when that is within one range of
    them (or nothing moves: a fixed run); otherwise (it would flatten their movement) the change
    from θ̂(0), the true value and θ̂(0) named in the legend."""
    lo = min(float(np.nanmin(v)) for _, v, _, _ in curves)
    hi = max(float(np.nanmax(v)) for _, v, _, _ in curves)
    span = max(hi - lo, 1e-9 * max(abs(lo), abs(hi), 1e-12))
    absolute = true is not None and (hi == lo or lo - span <= true <= hi + span)
    for j, (t, v, label, controller) in enumerate(curves):
        ax.plot(t, v if absolute else v - v[0], label=label, **style(controller, j))
    if absolute:
        ax.axhline(true, color="k", lw=1.0, ls=":", label=f"true {_unhat(symbol)} = {true:.4g}")
        ax.set_ylabel(f"{symbol} ({unit})")
        return
    start = ", ".join(sorted({f"{v[0]:.4g}" for _, v, _, _ in curves}))
    note = f"{symbol}(0) = {start}" + (f"; true {_unhat(symbol)} = {true:.4g} (off this scale)"
                                       if true is not None else "")
    ax.plot([], [], " ", label=note)
    ax.set_ylabel(f"{symbol} − {symbol}(0)\n({unit})")


def _unhat(symbol: str) -> str:
    return symbol.replace(r"\hat", "")


def moving_average(t: np.ndarray, u: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Centred n-sample moving average of u (only where the window is full), with its times."""
    n = max(1, min(n, u.size))
    avg = np.convolve(u, np.ones(n) / n, mode="valid")
    first = (n - 1) // 2
    return t[first:first + avg.size], avg


def u_panels(axes, t: np.ndarray, u: np.ndarray) -> None:
    """Fig. 9: (a) the whole run, raw u faint, its SMOOTH_S moving average over it, the y scale on
    the bulk of u (the start-up peak named when it is off scale); (b) the moving average alone, on
    its own scale: the shape; (c) the last ZOOM_S, where each period's value shows."""
    period = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    ts, us = moving_average(t, u, int(round(SMOOTH_S / period)) if period > 0 else 1)
    ax = axes[0]
    ax.plot(t, u, color="C4", lw=0.5, alpha=0.35, label=r"$u$, every period")
    ax.plot(ts, us, color="k", lw=1.2, label=f"{SMOOTH_S:g} s moving average")
    lo, hi = np.percentile(u, (0.5, 99.5)) if u.size else (0.0, 0.0)
    pad = 0.25 * max(hi - lo, 1e-9)
    ax.set_ylim(lo - pad, hi + pad)
    peak = int(np.argmax(np.abs(u))) if u.size else 0
    if u.size and not lo - pad <= u[peak] <= hi + pad:
        ax.plot([], [], " ", label=f"off scale: peak {u[peak]:.3g} m/s² at t = {t[peak]:.3f} s")
    ax.set_title("whole run")
    axes[1].plot(ts, us, color="k", lw=1.0, label=f"{SMOOTH_S:g} s moving average")
    axes[1].set_title(f"whole run, the {SMOOTH_S:g} s moving average on its own scale")
    zoom = t >= t[-1] - ZOOM_S if t.size else np.zeros(0, bool)
    ax = axes[2]
    ax.plot(t[zoom], u[zoom], color="C4", lw=0.8, marker=".", ms=1.5, label=r"$u$, every period")
    zs = ts >= t[-1] - ZOOM_S if t.size else np.zeros(0, bool)
    ax.plot(ts[zs], us[zs], color="k", lw=1.4, label=f"{SMOOTH_S:g} s moving average")
    ax.set_title(f"zoom on the last {min(ZOOM_S, float(t[-1] - t[0]) if t.size else 0.0):.3g} s")
    for ax in axes:
        ax.set_xlabel("time (s)")
        ax.set_ylabel(r"$u$ (m/s$^2$)")
        legend_outside(ax)
