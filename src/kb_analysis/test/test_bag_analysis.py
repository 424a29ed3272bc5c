"""kb_bag_analyze: metrics on synthetic bags known by hand, figures, report, comparison, bad input.

The bags are written with rosbags (testing/bag_fixtures.py): 20 s at 100 Hz, force error 0.1 N for
t < 10 s, 0.01 N afterwards except one sample of -0.04 N at t = 15 s; |u| peaks at 12.5 m/s².
The "stopped" bag has the nodes' /diagnostics with the controller's safe stop at t = 12.5 s, after
which the error is -2 N (the retract).
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
SRC = HERE.parent  # src/kb_analysis, the package's source
sys.path.insert(0, str(HERE))
try:
    import kb_analysis  # noqa: F401
except ImportError:  # not installed yet: use the source tree
    sys.path.insert(0, str(SRC))

from analysis_cli import cli  # noqa: E402
from bag_fixtures import (CONTROLLER, ERROR, OK, TS, U_SPIKE, default_error, diag_array,  # noqa: E402
                          diag_status, suite_diagnostics, write_bag)
from kb_analysis import metrics as km  # noqa: E402
from kb_analysis.reading import BagError, fast_decode_stamped, read_bag, safe_stop_status  # noqa: E402

# Values by hand (see the module docstring): 1000 samples at 0.1, 999 at 0.01, one at -0.04.
RMS_ALL = math.sqrt((1000 * 0.1**2 + 999 * 0.01**2 + 0.04**2) / 2000)
RMS_LAST = math.sqrt((999 * 0.01**2 + 0.04**2) / 1000)   # last 10 s = t in (9.99, 19.99]
PEAK_LAST = 0.04
THETA_TRUE = [0.0567 / 30.705, 1 / 30.705, 100.65 / 30.705]
TOL = 1e-9

# The stopped bag, by hand: samples k = 0..1250 (t <= 12.5 s) are tracked: 1000 at 0.1 N, 251 at
# 0.01 N; its last 10 s before the stop are t in (2.5, 12.5]: 749 at 0.1 N, 251 at 0.01 N.
STOP_T = 12.5
STOP_REASON = "contact force 8.053 N above the limit 8 N"
RMS_STOP = math.sqrt((1000 * 0.1**2 + 251 * 0.01**2) / 1251)
MEAN_STOP = (1000 * 0.1 + 251 * 0.01) / 1251
RMS_LAST_STOP = math.sqrt((749 * 0.1**2 + 251 * 0.01**2) / 1000)


def stopped_error(t: float) -> float:
    """The default error up to the stop at 12.5 s, then -2 N: the controller retracts."""
    return default_error(t) if t <= STOP_T + 1e-9 else -2.0


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("bags")
    return {
        "adaptive": write_bag(root / "adaptive_run"),
        "fixed_sqlite": write_bag(root / "fixed_run", storage="sqlite3", controller="fixed",
                                  error=lambda t: 0.5 * math.sin(2 * math.pi * t)),
        "stopped": write_bag(root / "stopped_run", error=stopped_error,
                             diagnostics=suite_diagnostics(20.0, (STOP_T, STOP_REASON))),
        "root": root,
    }


@pytest.fixture(scope="module")
def analysed(bags, tmp_path_factory):
    out = tmp_path_factory.mktemp("out") / "adaptive"
    res = cli(str(bags["adaptive"]), "--out", str(out))
    assert res.returncode == 0, res.stderr
    return out


# ---------------------------------------------------------------- metrics, known by hand

@pytest.mark.process
def test_metrics_json_exact(analysed):
    m = json.loads((analysed / "metrics.json").read_text())
    assert m["force_error_rms_N"] == pytest.approx(RMS_ALL, abs=TOL)
    assert m["force_error_rms_last10s_N"] == pytest.approx(RMS_LAST, abs=TOL)
    assert m["force_error_peak_last10s_N"] == pytest.approx(PEAK_LAST, abs=TOL)
    assert m["force_error_band_N"] == 0.05
    assert m["force_error_band_time_s"] == pytest.approx(10.0, abs=TOL)
    assert m["force_samples_matched"] == 2000
    assert m["contact_wrench_unmatched"] == 0 and m["force_reference_unmatched"] == 0
    assert m["control_input_abs_max"] == pytest.approx(abs(U_SPIKE), abs=TOL)
    assert m["theta_hat_final"] == pytest.approx([-0.1 + 0.14 * math.exp(-19.99 / 5),
                                                  0.8 - 0.3 * math.exp(-19.99 / 5),
                                                  20.0 + 30.0 * math.exp(-19.99 / 5)], abs=TOL)
    assert m["theta_hat_min"][0] < 0 < m["theta_hat_max"][0] == pytest.approx(0.04)
    assert m["theta_true"] == pytest.approx(THETA_TRUE, abs=TOL)
    assert m["control_period_s"] == pytest.approx(0.01) and "control_rate" in m["control_period_source"]
    assert m["timing_control_input_msgs_per_period"] == pytest.approx(1.0, abs=TOL)
    assert m["loop_missed_periods_total"] == 0
    assert m["loop_max_stamp_gap_s"] == pytest.approx(0.01, abs=TOL)
    assert m["run_controller"] == "adaptive"


@pytest.mark.unit
@pytest.mark.parametrize("band, expected", [(0.05, 10.0), (0.02, 15.01), (0.2, 0.0), (0.005, None)])
def test_band_time(bags, band, expected):
    data = read_bag(bags["adaptive"])
    m = km.compute_metrics(data, band=band)
    if expected is None:
        assert m["force_error_band_time_s"] is None
    else:
        assert m["force_error_band_time_s"] == pytest.approx(expected, abs=TOL)


@pytest.mark.unit
def test_pure_functions():
    t = np.arange(10) * 0.1
    e = np.array([1, -1, 0.5, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0])
    assert km.band_time(t, e, 0.1) == pytest.approx(0.6)
    assert km.band_time(t, e, 1.0) == 0.0
    assert km.band_time(t, np.r_[e[:-1], 3.0], 1.0) is None
    assert km.rms([3.0, -4.0]) == pytest.approx(math.sqrt(12.5))
    stamps = np.array([0, 10, 20, 60, 70], dtype=np.int64) * 1_000_000     # 10 ms period
    lt = km.loop_timing(stamps, 0.01)
    assert lt["missed_periods"] == 3 and lt["max_gap_s"] == pytest.approx(0.04)
    assert lt["msgs_per_period"] == pytest.approx(5 / 8)
    ia, ib, common = km.align_by_stamp(np.array([1, 2, 3, 5]), np.array([2, 3, 4, 5]))
    assert common.tolist() == [2, 3, 5] and ia.tolist() == [1, 2, 3] and ib.tolist() == [0, 1, 3]
    assert km.last_window_mask(np.arange(2000, dtype=np.int64) * 10_000_000, 10.0).sum() == 1000


@pytest.mark.unit
def test_unmatched_stamps_and_missed_periods(bags):
    bag = write_bag(bags["root"] / "gappy", drop_reference=[100, 200], drop_control=[500, 501, 502])
    m = km.compute_metrics(read_bag(bag))
    assert m["force_samples_matched"] == 1998
    assert m["contact_wrench_unmatched"] == 2 and m["force_reference_unmatched"] == 0
    rms = math.sqrt((998 * 0.1**2 + 999 * 0.01**2 + 0.04**2) / 1998)
    assert m["force_error_rms_N"] == pytest.approx(rms, abs=TOL)
    assert m["timing_control_input_missed_periods"] == 3
    assert m["timing_control_input_max_gap_s"] == pytest.approx(0.04, abs=TOL)
    assert m["timing_control_input_msgs_per_period"] == pytest.approx(1997 / 2000, abs=TOL)
    assert m["timing_force_reference_missed_periods"] == 2
    assert m["loop_missed_periods_total"] == 5
    # 1998 estimates vs 1997 control inputs is impossible here; drop one estimate only:
    bag2 = write_bag(bags["root"] / "est_gap", drop_estimates=[7])
    data = read_bag(bag2)
    assert "log time" in data.series["parameter_estimates"].time_source
    assert any("timed by log time" in n for n in data.notes)


@pytest.mark.unit
def test_sqlite3_bag_and_fast_decoder(bags):
    data = read_bag(bags["fixed_sqlite"])
    assert data.storage == "sqlite3" and data.run["controller"] == "fixed"
    m = km.compute_metrics(data)
    e = 0.5 * np.sin(2 * np.pi * np.arange(2000) / 100)
    assert m["force_error_rms_N"] == pytest.approx(float(np.sqrt(np.mean(e**2))), abs=TOL)
    # the fast CDR decoder agrees with the full deserializer for every frame_id length
    T = TS.types
    for frame in ("", "w", "world", "a_longer_frame_name"):
        for typ, msg in (
            ("geometry_msgs/msg/WrenchStamped", T["geometry_msgs/msg/WrenchStamped"](
                header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
                    sec=12, nanosec=345), frame_id=frame),
                wrench=T["geometry_msgs/msg/Wrench"](
                    force=T["geometry_msgs/msg/Vector3"](x=1.0, y=2.0, z=3.0),
                    torque=T["geometry_msgs/msg/Vector3"](x=4.0, y=5.0, z=6.0)))),
            ("geometry_msgs/msg/PoseStamped", T["geometry_msgs/msg/PoseStamped"](
                header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
                    sec=1, nanosec=2), frame_id=frame),
                pose=T["geometry_msgs/msg/Pose"](
                    position=T["geometry_msgs/msg/Point"](x=0.1, y=0.2, z=0.3),
                    orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.6, w=0.8)))),
        ):
            stamp, vals = fast_decode_stamped(TS.serialize_cdr(msg, typ), typ)
            assert stamp == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            assert vals[:3] in ([1.0, 2.0, 3.0], [0.1, 0.2, 0.3])


# ---------------------------------------------------------------- figures and report

FIGURES = ("fig4_tissue_motion.png", "fig5_desired_force.png", "fig6_7_force_tracking.png",
           "fig8_parameter_estimates.png", "fig9_control_input.png")


@pytest.mark.process
@pytest.mark.parametrize("name", FIGURES)
def test_figures_written(analysed, name):
    from kb_analysis.figures import image_stats
    st = image_stats(analysed / name)
    assert st["bytes"] > 20_000
    assert st["shape"][0] > 300 and st["shape"][1] > 600
    assert st["variance"] > 1e-3


@pytest.mark.process
def test_report_lists_metrics_parameters_and_figures(analysed):
    text = (analysed / "report.md").read_text()
    m = json.loads((analysed / "metrics.json").read_text())
    for key in ("force_error_rms_N", "force_error_rms_last10s_N", "force_error_peak_last10s_N",
                "force_error_band_time_s", "theta_hat_final", "control_input_abs_max",
                "loop_missed_periods_total"):
        assert f"`{key}`" in text
    assert f"{m['force_error_rms_N']:.6g}" in text
    for name in FIGURES:
        assert f"]({name})" in text
    for param in ("alpha", "beta", "gamma", "control_rate", "theta_hat_0", "L3"):
        assert f"| {param} |" in text
    assert "| controller | adaptive |" in text
    # the live change written half way through the run (t = 10 s)
    assert "| 10 | /adaptive_force_controller | k | 2.5 |" in text
    assert m["parameter_changes_count"] == 1


@pytest.mark.process
def test_a_run_shorter_than_the_last_window_says_so(bags, tmp_path, analysed):
    short = write_bag(bags["root"] / "short_run", duration=2.0)
    res = cli(str(short), "--out", str(tmp_path / "short"))
    assert res.returncode == 0, res.stderr
    text = (tmp_path / "short" / "report.md").read_text()
    assert '`short_run` lasts 1.99 s, less than the 10 s window: its "last 10 s" figures are of the whole run.' in text
    assert "less than the 10 s window" not in (analysed / "report.md").read_text()  # a 20 s run


@pytest.mark.process
def test_compare(bags, tmp_path):
    out = tmp_path / "cmp"
    res = cli("--compare", str(bags["fixed_sqlite"]), str(bags["adaptive"]), "--out", str(out))
    assert res.returncode == 0, res.stderr
    text = (out / "comparison.md").read_text()
    assert "| metric | fixed | adaptive |" in text
    assert "](compare_error.png)" in text and "kb.run/controller" in text
    both = json.loads((out / "comparison.json").read_text())
    assert both["adaptive"]["force_error_rms_N"] == pytest.approx(RMS_ALL, abs=TOL)
    assert both["fixed"]["force_error_rms_N"] == pytest.approx(0.5 / math.sqrt(2), abs=1e-6)
    for sub in ("fixed", "adaptive"):
        assert (out / sub / "metrics.json").is_file() and (out / sub / "report.md").is_file()
    assert (out / "compare_error.png").stat().st_size > 20_000


@pytest.mark.process
def test_foreign_bag_topic_override_and_no_metadata(bags, tmp_path):
    bag = write_bag(tmp_path / "foreign", duration=3.0, custom=False,
                    rename={"/tissue/contact_wrench": "/robot/contact",
                            "/force_reference": "/ref"},
                    omit=["/tissue/pose", "/adaptive_force_controller/parameter_estimates"])
    res = cli(str(bag), "--out", str(tmp_path / "o1"))
    assert res.returncode == 2
    assert "/tissue/contact_wrench" in res.stderr and "--topic" in res.stderr
    out = tmp_path / "o2"
    res = cli(str(bag), "--out", str(out), "--topic", "contact_wrench=/robot/contact",
              "--topic", "/force_reference=/ref", "--rate", "50")
    assert res.returncode == 0, res.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["control_period_s"] == pytest.approx(0.02) and m["control_period_source"] == "--rate"
    assert m["theta_true"] is None and m["theta_hat_final"] is None
    assert m["timing_contact_wrench_msgs_per_period"] == pytest.approx(2.0, rel=0.01)
    text = (out / "report.md").read_text()
    assert "**not recorded**" in text and "`/robot/contact`" in text
    assert not (out / "fig4_tissue_motion.png").exists()
    assert (out / "fig9_control_input.png").exists()
    # without --rate: the median stamp spacing
    m2 = km.compute_metrics(read_bag(bag, {"contact_wrench": "/robot/contact",
                                           "force_reference": "/ref"}))
    assert m2["control_period_s"] == pytest.approx(0.01) and "median" in m2["control_period_source"]


# ---------------------------------------------------------------- safe stop, ended early

@pytest.mark.process
def test_safe_stop_is_found_and_the_tracking_metrics_end_at_it(bags, tmp_path):
    data = read_bag(bags["stopped"])
    assert data.safe_stop is not None and data.safe_stop.source == "status message"
    assert data.safe_stop.stamp_ns == 12_500_000_000 and data.safe_stop.reason == STOP_REASON
    out = tmp_path / "stopped"
    res = cli(str(bags["stopped"]), "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert "ended in the safe stop at t = 12.500 s" in res.stdout
    m = json.loads((out / "metrics.json").read_text())
    assert m["safe_stop"] == {"at_s": STOP_T, "reason": STOP_REASON}
    assert m["diagnostics_recorded"] is True
    assert m["tracking_window_end_s"] == pytest.approx(STOP_T, abs=TOL)
    assert m["tracking_duration_s"] == pytest.approx(STOP_T, abs=TOL)
    assert m["force_samples_tracked"] == 1251 and m["force_samples_matched"] == 2000
    assert m["force_error_rms_N"] == pytest.approx(RMS_STOP, abs=TOL)
    assert m["force_error_mean_N"] == pytest.approx(MEAN_STOP, abs=TOL)
    assert m["force_error_abs_max_N"] == pytest.approx(0.1, abs=TOL)        # not the -2 N retract
    assert m["force_error_rms_last10s_N"] == pytest.approx(RMS_LAST_STOP, abs=TOL)
    assert m["force_error_peak_last10s_N"] == pytest.approx(0.1, abs=TOL)
    assert m["force_error_band_time_s"] == pytest.approx(10.0, abs=TOL)   # never, over the whole run
    assert m["duration_s"] == pytest.approx(19.99, abs=TOL)                # the recording is whole
    assert m["planned_duration_s"] == 20.0 and m["ended_early"] is False
    # band 0.02: the -0.04 N sample at t = 15 s is after the stop, so it does not count
    assert km.compute_metrics(data, band=0.02)["force_error_band_time_s"] == pytest.approx(10.0, abs=TOL)

    text = (out / "report.md").read_text()
    top = text.split("## Key metrics")[0]
    assert ("**The run ended in the controller's safe stop at t = 12.500 s: contact force 8.053 N "
            "above the limit 8 N.**") in top
    assert "cover t ∈ [0, 12.5] s only, up to the stop" in top
    assert "- safe stop (controller status on `/diagnostics`): at t = 12.500 s: " + STOP_REASON in top
    assert f"| force error RMS, up to the safe stop | {RMS_STOP:.6g} | N |" in text
    assert "| force error RMS, last 10 s before the safe stop |" in text
    assert "| force-tracking metrics computed up to | 12.5 | s |" in text
    assert "ended early" not in top


@pytest.mark.process
def test_no_diagnostics_means_no_safe_stop_information(analysed):
    m = json.loads((analysed / "metrics.json").read_text())
    assert m["safe_stop"] is None and m["diagnostics_recorded"] is False
    assert m["tracking_window_end_s"] == pytest.approx(19.99, abs=TOL)
    assert m["force_samples_tracked"] == 2000
    assert m["force_error_rms_N"] == pytest.approx(RMS_ALL, abs=TOL)      # the whole run
    text = (analysed / "report.md").read_text()
    assert "- safe stop (controller status on `/diagnostics`): not known (`/diagnostics` not recorded)" in text
    assert "topic /diagnostics absent" in text
    assert "ended in the controller's safe stop" not in text
    assert "| force error RMS, whole run |" in text


@pytest.mark.process
def test_diagnostics_without_a_stop_and_malformed_or_unrelated_statuses(tmp_path):
    good = TS.serialize_cdr(diag_array(3_000_000_000, diag_status(CONTROLLER, OK, "tracking")),
                            "diagnostic_msgs/msg/DiagnosticArray")
    extra = [
        (1_500_000_000, b"\x00\x01\x00\x00\xff\xff"),                   # too short for a header
        (2_500_000_000, good[:len(good) // 2]),                               # cut in half
        (3_500_000_000, diag_array(3_500_000_000, diag_status(                # another node's
            "force_filter", ERROR, "SAFE STOP since t = 3.500 s: not the controller's"))),
        (4_500_000_000, diag_array(4_500_000_000, diag_status(                # no safe stop
            CONTROLLER, ERROR, "inputs older than 5 periods"))),
    ]
    diag = suite_diagnostics(5.0) + extra
    bag = write_bag(tmp_path / "odd_diag", duration=5.0, diagnostics=diag)
    out = tmp_path / "o"
    res = cli(str(bag), "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["safe_stop"] is None and m["diagnostics_recorded"] is True
    assert m["force_samples_tracked"] == m["force_samples_matched"] == 500
    text = (out / "report.md").read_text()
    note = f"- 2 of {len(diag)} message(s) on /diagnostics could not be decoded (malformed); ignored"
    assert note in text
    assert "- safe stop (controller status on `/diagnostics`): none" in text
    # /diagnostics of another type: a note, not an error
    bag2 = write_bag(tmp_path / "diag_type", duration=1.0, diagnostics=suite_diagnostics(1.0),
                     wrong_type={"/diagnostics": "std_msgs/msg/Float64"})
    res = cli(str(bag2), "--out", str(tmp_path / "o2"))
    assert res.returncode == 0, res.stderr
    text = (tmp_path / "o2" / "report.md").read_text()
    assert ("topic /diagnostics has type std_msgs/msg/Float64, expected "
            "diagnostic_msgs/msg/DiagnosticArray: the controller's safe stop") in text
    assert "not known (`/diagnostics` not readable)" in text
    assert json.loads((tmp_path / "o2" / "metrics.json").read_text())["diagnostics_recorded"] is False


@pytest.mark.unit
def test_safe_stop_time_from_the_message_else_the_header_stamp(tmp_path):
    def arr(stamp_s, *statuses):
        return diag_array(int(round(stamp_s * 1e9)), *statuses)

    # the status published at once: its stamp is the stop's time to the ns
    stop, note = safe_stop_status(arr(0.6551, diag_status("/ns/" + CONTROLLER, ERROR,
                                                          "SAFE STOP since t = 0.655 s: a: b")))
    assert (stop.at_s, stop.stamp_ns, stop.reason, note) == (0.655, 655_100_000, "a: b", None)
    # only a later periodic status: the message's time, not the later stamp
    stop, note = safe_stop_status(arr(1.2, diag_status(CONTROLLER, ERROR,
                                                       "SAFE STOP since t = 0.655 s: r")))
    assert (stop.at_s, stop.stamp_ns, stop.source, note) == (0.655, 655_000_000, "status message", None)
    # no readable time: the header stamp, with a note
    stop, note = safe_stop_status(arr(0.7, diag_status(CONTROLLER, ERROR, "SAFE STOP: r r")))
    assert (stop.at_s, stop.stamp_ns, stop.reason, stop.source) == (0.7, 700_000_000, "r r", "header stamp")
    assert "gives no readable time" in note and "0.700 s" in note
    stop, _ = safe_stop_status(arr(0.7, diag_status(CONTROLLER, ERROR, "SAFE STOP since t = nan s: r")))
    assert stop.source == "header stamp"
    # other statuses are no safe stop
    assert safe_stop_status(arr(1.0, diag_status("force_filter", ERROR, "SAFE STOP since t = 1.000 s: x"),
                                diag_status(CONTROLLER, OK, "tracking the force reference"))) == (None, None)
    # in a bag: the first stop, cut there; the note is in the report
    diag = suite_diagnostics(3.0) + [
        (1_200_000_000, arr(1.2, diag_status(CONTROLLER, ERROR, "SAFE STOP, time garbled: r"))),
        (2_000_000_000, arr(2.0, diag_status(CONTROLLER, ERROR, "SAFE STOP since t = 1.900 s: later")))]
    bag = write_bag(tmp_path / "garbled", duration=3.0, diagnostics=diag)
    data = read_bag(bag)
    assert data.safe_stop.stamp_ns == 1_200_000_000 and data.safe_stop.source == "header stamp"
    assert any("gives no readable time; its header stamp (1.200 s) is used" in n for n in data.notes)
    m = km.compute_metrics(data)
    assert m["safe_stop"] == {"at_s": 1.2, "reason": "time garbled: r"}
    assert m["force_samples_tracked"] == 121
    assert m["force_error_rms_N"] == pytest.approx(0.1, abs=TOL)


@pytest.mark.process
def test_a_run_stopped_before_its_planned_duration_is_said_to_end_early(bags, tmp_path):
    bag = write_bag(bags["root"] / "cut_short", duration=3.5, run={"duration": 10.0})
    out = tmp_path / "early"
    res = cli(str(bag), "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert "ended early: 3.49 of the planned 10 s" in res.stdout
    m = json.loads((out / "metrics.json").read_text())
    assert m["planned_duration_s"] == 10.0 and m["ended_early"] is True
    assert m["duration_s"] == pytest.approx(3.49, abs=TOL)
    text = (out / "report.md").read_text()
    top = text.split("## Key metrics")[0]
    assert "**The run ended early: recorded 3.49 s of the planned 10 s**" in top
    assert "- duration (aligned force samples): 3.49 s of the planned 10 s;" in top
    # a complete run (its last stamp one period before the end) is not early; no plan: not known
    assert km.ended_early(1.999, 2.0, 0.001) is False and km.ended_early(1.997, 2.0, 0.001) is True
    assert km.ended_early(1.0, None, 0.001) is None
    assert km.planned_duration({"duration": "ten"}) is None and km.planned_duration(None) is None
    m2 = km.compute_metrics(read_bag(bags["adaptive"]))
    assert m2["planned_duration_s"] == 20.0 and m2["ended_early"] is False
    foreign = write_bag(tmp_path / "no_meta", duration=1.0, custom=False)
    m3 = km.compute_metrics(read_bag(foreign))
    assert m3["planned_duration_s"] is None and m3["ended_early"] is None


@pytest.mark.process
def test_compare_shows_the_safe_stop_of_each_run(bags, tmp_path):
    out = tmp_path / "cmp_stop"
    res = cli("--compare", str(bags["stopped"]), str(bags["adaptive"]), "--out", str(out))
    assert res.returncode == 0, res.stderr
    text = (out / "comparison.md").read_text()
    assert "| metric | stopped_run | adaptive_run |" in text
    assert ("| safe stop | at t = 12.500 s: contact force 8.053 N above the limit 8 N "
            "| not known (`/diagnostics` not recorded) |") in text
    assert "cover `stopped_run` up to its safe stop at t = 12.500 s only" in text
    both = json.loads((out / "comparison.json").read_text())
    assert both["stopped_run"]["force_error_rms_N"] == pytest.approx(RMS_STOP, abs=TOL)
    assert both["adaptive_run"]["safe_stop"] is None


@pytest.mark.unit
def test_last_window_titles_say_the_window_actually_shown(bags, monkeypatch, tmp_path):
    from kb_analysis import figures
    assert figures.last_window_phrase([("a", 19.99), ("b", 20.0)], 10) == "last 10 s of each run"
    assert figures.last_window_phrase([("a", 19.99)], 10) == "last 10 s"
    assert figures.last_window_phrase([("fixed", 1.99), ("adaptive", 1.99)], 10) == \
        "each whole run (1.99 s, 1.99 s: shorter than the 10 s window)"
    assert figures.last_window_phrase([("fixed", 1.99), ("adaptive", 19.99)], 10) == \
        "last 10 s of each run (the whole run for fixed: 1.99 s)"
    titles = []
    monkeypatch.setattr(figures, "_save", lambda fig, path: titles.append(
        [ax.get_title() for ax in fig.axes]) or path)
    short = [read_bag(write_bag(tmp_path / f"s{i}", duration=2.0, controller=c))
             for i, c in enumerate(("fixed", "adaptive"))]
    figures.compare_error(short, tmp_path / "c.png", 0.05, 10.0)
    assert titles[-1][1] == "force error, each whole run (1.99 s, 1.99 s: shorter than the 10 s window)"
    figures.fig6_7_force_tracking(short[0], tmp_path / "f.png", 0.05, 10.0)
    assert titles[-1][2] == "force error, zoom on the whole run (1.99 s: shorter than the 10 s window)"
    figures.fig6_7_force_tracking(read_bag(bags["adaptive"]), tmp_path / "g.png", 0.05, 10.0)
    assert titles[-1][2] == "force error, zoom on the last 10 s"
    figures.write_figures(read_bag(bags["adaptive"]), tmp_path / "w", 0.05, 5.0)  # kb_bag_analyze --window 5
    assert "force error, zoom on the last 5 s" in [t for fig in titles for t in fig]


# ---------------------------------------------------------------- bad input

def _assert_clean_error(res: subprocess.CompletedProcess, *fragments: str) -> None:
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("kb_bag_analyze: error: "), res.stderr
    for f in fragments:
        assert f in lines[0], (f, lines[0])


@pytest.mark.process
def test_bad_not_a_bag(tmp_path):
    d = tmp_path / "plain"
    d.mkdir()
    (d / "notes.txt").write_text("hello")
    _assert_clean_error(cli(str(d), "--out", str(tmp_path / "o")), "not a rosbag2 bag")
    _assert_clean_error(cli(str(d / "notes.txt"), "--out", str(tmp_path / "o")), "not a rosbag2 bag")
    _assert_clean_error(cli(str(tmp_path / "nowhere"), "--out", str(tmp_path / "o")),
                        "no such file or directory")


@pytest.mark.process
def test_bad_truncated_mcap(bags, tmp_path):
    bag = tmp_path / "cut"
    shutil.copytree(bags["adaptive"], bag)
    mcap = next(bag.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    _assert_clean_error(cli(str(bag), "--out", str(tmp_path / "o")), "truncated or corrupt")


@pytest.mark.process
def test_bad_truncated_sqlite(bags, tmp_path):
    bag = tmp_path / "cut_db"
    shutil.copytree(bags["fixed_sqlite"], bag)
    db = next(bag.glob("*.db3"))
    db.write_bytes(db.read_bytes()[: db.stat().st_size // 2])
    _assert_clean_error(cli(str(bag), "--out", str(tmp_path / "o")), "truncated or corrupt")


@pytest.mark.process
def test_bad_missing_metadata(bags, tmp_path):
    bag = tmp_path / "nometa"
    shutil.copytree(bags["adaptive"], bag)
    (bag / "metadata.yaml").unlink()
    _assert_clean_error(cli(str(bag), "--out", str(tmp_path / "o")), "metadata.yaml is missing")


@pytest.mark.process
def test_bad_missing_topic(tmp_path):
    bag = write_bag(tmp_path / "noref", duration=1.0, omit=["/force_reference"])
    _assert_clean_error(cli(str(bag), "--out", str(tmp_path / "o")),
                        "lacks topic /force_reference")


@pytest.mark.process
def test_bad_wrong_type(tmp_path):
    bag = write_bag(tmp_path / "wrongtype", duration=1.0,
                    wrong_type={"/tissue/contact_wrench": "std_msgs/msg/Float64"})
    _assert_clean_error(cli(str(bag), "--out", str(tmp_path / "o")),
                        "/tissue/contact_wrench has type std_msgs/msg/Float64",
                        "expected geometry_msgs/msg/WrenchStamped")


@pytest.mark.process
def test_bad_command_line(bags, tmp_path):
    _assert_clean_error(cli(str(bags["adaptive"]), "--out", str(tmp_path / "o"), "--topic", "nope"),
                        "NAME=/topic")
    _assert_clean_error(cli(str(bags["adaptive"]), "--out", str(tmp_path / "o"),
                            "--topic", "bogus=/x"), "unknown name 'bogus'")
    _assert_clean_error(cli("--compare", str(bags["adaptive"]), "--out", str(tmp_path / "o")),
                        "two or more bags")
    with pytest.raises(BagError):
        read_bag(tmp_path / "missing")


@pytest.mark.unit
def test_the_notes_say_none_only_when_there_is_none(bags, tmp_path):
    from kb_analysis.report import write_report
    data = read_bag(bags["adaptive"])
    data.notes = []  # a bag with nothing to note but the estimates' timing
    text = write_report(data, km.compute_metrics(data), {}, tmp_path).read_text()
    notes = text.split("## Notes\n\n")[1].strip().splitlines()
    assert len(notes) == 1 and "parameter estimates" in notes[0] and "timing" in notes[0]


@pytest.mark.unit
def test_metadata_counts_the_storage_does_not_hold_are_noted_in_the_report(tmp_path):
    import yaml
    from kb_analysis.reading import read_bag
    bag = write_bag(tmp_path / "inflated_counts", duration=1.0)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    for topic in meta["rosbag2_bagfile_information"]["topics_with_message_count"]:
        topic["message_count"] = 999_999_999_999
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
    assert ("metadata.yaml disagrees with the storage: /force_reference: 999999999999 in metadata.yaml, 100 in the "
            "storage") in read_bag(bag).notes  # kb_bag_analyze's report
