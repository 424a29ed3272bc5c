"""Figures a reader can read (θ̂ on scales that show their movement, u's shape, legends off the
data) and reports whose metric names follow --window and whose parameter table holds no internals."""
from __future__ import annotations

import copy
import json

import matplotlib
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bag_fixtures import PARAMETERS, write_bag  # noqa: E402
from kb_analysis.panels import legend_outside, theta_panel, u_panels  # noqa: E402
from analysis_cli import cli  # noqa: E402

T = np.linspace(0.0, 45.0, 4501)


def legend_texts(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


@pytest.mark.unit
def test_theta_panels_show_the_movement_and_the_true_value_where_it_is_in_range():
    fig, (moving, near, flat) = plt.subplots(3, 1)
    theta3 = 50.0 + 0.056 * T / 45.0  # moves 0.056 in 45 s (the demo's θ̂3); true 3.28: far off
    theta_panel(moving, [(T, np.full_like(T, 50.0), "fixed", "fixed"), (T, theta3, "adaptive", "adaptive")],
                3.28, r"$\hat\theta_3$", "1/s")
    fixed_line, adaptive_line = moving.lines[:2]
    assert adaptive_line.get_ydata()[0] == 0.0 and adaptive_line.get_ydata()[-1] > 0.05  # the change from θ̂(0)
    assert fixed_line.get_linestyle() == "--" and fixed_line.get_linewidth() > adaptive_line.get_linewidth()
    assert fixed_line.get_zorder() < adaptive_line.get_zorder()  # the constant fixed run never hides the other
    legend_outside(moving)
    assert r"$\hat\theta_3$(0) = 50; true $\theta_3$ = 3.28 (off this scale)" in legend_texts(moving)
    low, high = moving.get_ylim()
    assert high - low < 0.1  # its own scale: 0.056 fills it

    theta1 = 0.04 - 0.14 * (1 - np.exp(-T))  # -0.1 ... 0.04 around a true 0.0018: the true line fits
    theta_panel(near, [(T, theta1, "adaptive", "adaptive")], 0.0018, r"$\hat\theta_1$", "m/N")
    assert near.lines[0].get_ydata()[0] == 0.04 and list(near.lines[1].get_ydata()) == [0.0018, 0.0018]
    theta_panel(flat, [(T, np.full_like(T, 0.5), "fixed", "fixed")], 0.0326, r"$\hat\theta_2$", "m/(N·s)")
    assert list(flat.lines[1].get_ydata()) == [0.0326, 0.0326]  # nothing moves: both values shown as they are

    fig.canvas.draw()
    box, axes_box = moving.get_legend().get_window_extent(), moving.get_window_extent()
    assert box.x0 >= axes_box.x1  # the legend right of the data, not on it
    plt.close(fig)


@pytest.mark.unit
def test_u_panels_scale_on_the_bulk_name_the_start_spike_and_smooth():
    t = np.arange(0.0, 10.0, 0.001)
    u = 0.3 * np.sin(2 * np.pi * t) + 4.0 * (-1.0) ** np.arange(t.size)  # the shape under a ±4 m/s² band
    u[7] = -11.8  # the start-up spike
    fig, axes = plt.subplots(3, 1)
    u_panels(axes, t, u)
    low, high = axes[0].get_ylim()
    assert -11.8 < low and high < 8.0  # the ±4.3 bulk, padded
    assert "off scale: peak -11.8 m/s² at t = 0.007 s" in legend_texts(axes[0])
    ts, smooth = axes[1].lines[0].get_xdata(), axes[1].lines[0].get_ydata()  # the 0.1 s moving average
    after = ts > 0.2  # past the spike's window
    assert smooth.size == t.size - 99 and np.max(np.abs(smooth - 0.3 * np.sin(2 * np.pi * ts))[after]) < 0.01
    assert axes[2].get_xlim()[0] > 7.5  # the zoom: the last 2 s
    plt.close(fig)


@pytest.mark.process
def test_metric_names_and_labels_follow_the_window(tmp_path):
    short = write_bag(tmp_path / "short_run", duration=2.0)
    windowed, default = tmp_path / "w", tmp_path / "d"
    assert cli(str(short), "--out", str(windowed), "--window", "1.5").returncode == 0
    assert cli(str(short), "--out", str(default)).returncode == 0
    metrics = json.loads((windowed / "metrics.json").read_text())
    assert "force_error_rms_last1.5s_N" in metrics and "force_error_peak_last1.5s_N" in metrics
    assert not any("last10s" in key for key in metrics)
    report = (windowed / "report.md").read_text()
    assert "| force error RMS, last 1.5 s |" in report and "last 10 s" not in report
    report = (default / "report.md").read_text()
    assert "| force error RMS, whole run (1.99 s: shorter than the 10 s window) |" in report
    assert "force_error_rms_last10s_N" in json.loads((default / "metrics.json").read_text())


@pytest.mark.process
def test_the_parameters_that_differ_leave_out_rclpy_and_runner_internals(tmp_path):
    nodes = copy.deepcopy(PARAMETERS)
    for params in nodes.values():
        params.update(use_sim_time=False, start_type_description_service=True)
    nodes["d2m2_plant"]["wait_for_nodes"] = "tissue_sim,kb_recorder"
    engine = copy.deepcopy(PARAMETERS)
    engine["adaptive_force_controller"]["k"] = 2.0
    a = write_bag(tmp_path / "nodes_run", parameters=nodes)
    b = write_bag(tmp_path / "engine_run", parameters=engine)
    assert cli("--compare", str(a), str(b), "--out", str(tmp_path / "cmp")).returncode == 0
    table = (tmp_path / "cmp" / "comparison.md").read_text().split("## Parameters that differ between the runs")[1]
    assert "| adaptive_force_controller/k | 3.0 | 2.0 |" in table.replace("3 |", "3.0 |").replace("2 |", "2.0 |")
    for internal in ("use_sim_time", "start_type_description_service", "wait_for_nodes"):
        assert internal not in table
