"""kb_sweep_summary: a real kb_sweep study in groups (mean, std, min, max over the ok runs);
a file that is not a whole kb_sweep CSV gets one line and exit 2, a cut last line a warning."""
import csv
import io
import os
import statistics
import subprocess

import pytest

from node_procs import BIN
from kb_experiments import sweep_summary
from kb_experiments.study_csv import header

K = "adaptive_force_controller.k"
SEED = "tissue_sim.seed"
RMS = "force_error_rms_window_N"


@pytest.fixture(scope="module")
def study_csv(tmp_path_factory) -> str:
    """A real study: k 0.25 / 0.5 over seeds 1, 2, 3, written by kb_sweep."""
    path = tmp_path_factory.mktemp("study") / "study.csv"
    out = subprocess.run([str(BIN / "kb_sweep"), "--param", K, "0.25", "0.5", "--param", SEED, "1", "2", "3",
                          "--duration", "0.2", "--quiet"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    path.write_text(out.stdout)
    return str(path)


def summarize(capsys, *args) -> tuple[int, list, str]:
    """kb_sweep_summary's exit status, its CSV rows (dicts) and its stderr."""
    code = sweep_summary.main(list(args))
    out, err = capsys.readouterr()
    return code, list(csv.DictReader(io.StringIO(out))), err


def rows_of(path: str) -> list:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.process
def test_by_default_the_seeds_are_replicates_of_each_swept_value(capsys, study_csv):
    code, groups, err = summarize(capsys, study_csv)
    assert code == 0, err
    assert [g[K] for g in groups] == ["0.25", "0.5"] and SEED not in groups[0]
    runs = rows_of(study_csv)
    for g in groups:
        rms = [float(r[RMS]) for r in runs if r[K] == g[K]]
        assert (g["runs"], g["ok"], g["safe_stop"], g["error"]) == ("3", "3", "0", "0")
        assert float(g[f"{RMS}_mean"]) == pytest.approx(statistics.fmean(rms), rel=1e-15)
        assert float(g[f"{RMS}_std"]) == pytest.approx(statistics.stdev(rms), rel=1e-12)
        assert (float(g[f"{RMS}_min"]), float(g[f"{RMS}_max"])) == (min(rms), max(rms))
        assert (g["scenario"], g["controller"], g["duration_s"]) == ("paper", "kb_identified", "0.2")


@pytest.mark.process
def test_by_names_the_groups_and_by_alone_makes_one(capsys, study_csv):
    code, groups, _ = summarize(capsys, study_csv, "--by", SEED)
    assert code == 0 and [g[SEED] for g in groups] == ["1", "2", "3"] and {g["runs"] for g in groups} == {"2"}
    code, groups, _ = summarize(capsys, study_csv, "--by")
    assert code == 0 and len(groups) == 1 and groups[0]["runs"] == "6"


@pytest.mark.unit
def test_runs_that_did_not_end_ok_are_counted_not_averaged(capsys, tmp_path):
    ok = ["0", "paper", "adaptive", "1.0", "1.0", "0.5", "ok", "", "0.02", "0.05", "3.1", "4.0", "1", "2", "3", "", "1.0"]
    stop = ["1", "paper", "adaptive", "1.0", "1.0", "0.5", "safe stop", "above 8 N", "", "", "9.0", "50.0", "1", "2",
            "3", "0.4", "1.0"]
    error = ["2", "paper", "adaptive", "1.0", "1.0", "0.5", "error", "ValueError: x", *[""] * 8, "1.0"]
    path = tmp_path / "study.csv"
    path.write_text("\n".join(",".join(r) for r in (header([K]), ok, stop, error)) + "\n")
    code, groups, err = summarize(capsys, str(path))
    assert code == 0, err
    (g,) = groups
    assert (g["runs"], g["ok"], g["safe_stop"], g["error"]) == ("3", "1", "1", "1")
    assert (g[f"{RMS}_mean"], g[f"{RMS}_std"], g["max_abs_f_e_N_max"]) == ("0.02", "", "3.1")


@pytest.mark.process
def test_a_last_line_cut_short_is_left_out_with_a_warning(capsys, study_csv, tmp_path):
    text = open(study_csv).read()
    cut = tmp_path / "cut.csv"
    cut.write_text(text[:text.rstrip("\n").rindex("\n") + 30])  # a study killed while it wrote its last row
    code, groups, err = summarize(capsys, str(cut), "--by")
    assert code == 0, err
    assert groups[0]["runs"] == "5" and "last line is cut short" in err


BAD_FILES = {
    "empty": ("", "is empty"),
    "header only": (",".join(header([K])) + "\n", "holds no runs"),
    "another CSV": ("t,f_e\n0.0,1.0\n", "not a kb_sweep CSV"),
    "a bad middle line": (",".join(header([K])) + "\n0,paper\n" + "1,paper,adaptive,1,1,0.5,ok,,0.1,0.1,1,1,1,1,1,,1\n",
                          "line 2: 2 fields, the header has 17"),
    "a bad figure": (",".join(header([K])) + "\n0,paper,adaptive,1,1,0.5,ok,,nan,0.1,1,1,1,1,1,,1\n",
                     "force_error_rms_window_N = 'nan' is not a finite number"),
    "an unknown outcome": (",".join(header([K])) + "\n0,paper,adaptive,1,1,0.5,done,,0.1,0.1,1,1,1,1,1,,1\n",
                           "outcome 'done' is none of"),
    "two studies": (",".join(header([K])) + "\n" + "0,paper,adaptive,1,1,0.5,ok,,0.1,0.1,1,1,1,1,1,,1\n" * 2,
                    "run 0 appears twice"),
}


@pytest.mark.unit
@pytest.mark.parametrize("case", BAD_FILES)
def test_a_file_that_is_not_a_whole_study_gets_one_line_and_exit_2(capsys, tmp_path, case):
    text, message = BAD_FILES[case]
    path = tmp_path / "study.csv"
    path.write_text(text)
    code, groups, err = summarize(capsys, str(path))
    assert (code, groups) == (2, [])
    assert err.startswith("kb_sweep_summary: error: ") and message in err and err.count("\n") == 1


@pytest.mark.process
def test_a_missing_file_and_an_unknown_column_get_one_line_and_exit_2(capsys, study_csv, tmp_path):
    code, _, err = summarize(capsys, str(tmp_path / "nope.csv"))
    assert code == 2 and "cannot read" in err and "No such file" in err
    code, _, err = summarize(capsys, study_csv, "--by", "k")
    assert code == 2 and f"not a swept column of the study (swept: {K}, {SEED})" in err


@pytest.mark.process
def test_a_closed_stdout_ends_it_quietly(study_csv):
    read, write = os.pipe()
    os.close(read)  # as `| head` that has gone
    proc = subprocess.run([str(BIN / "kb_sweep_summary"), study_csv], stdout=write, stderr=subprocess.PIPE,
                          text=True, timeout=60)
    os.close(write)
    assert proc.returncode == 141 and "Traceback" not in proc.stderr


@pytest.fixture(scope="module")
def monte_carlo_csv(tmp_path_factory) -> str:
    """A 6-run Monte Carlo study from the command line: 3 draws, both controllers; a low oscillation
    guard threshold (no gain step: guard_steps 0) ends some in the safe stop (a force limit below Fd's
    peak is refused)."""
    path = tmp_path_factory.mktemp("mc") / "mc.csv"
    out = subprocess.run([str(BIN / "kb_sweep"), "--sample", "tissue_sim.heart_frequency", "0.8", "2.0",
                          "--sample", "adaptive_force_controller.guard_threshold", "0.5", "8.0", "--runs", "3",
                          "--param", "adaptive_force_controller.guard_steps", "0",
                          "--controller", "adaptive", "fixed", "--duration", "0.3", "--quiet"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    path.write_text(out.stdout)
    return str(path)


@pytest.mark.process
def test_a_monte_carlo_map_is_a_png_per_pair_and_the_threshold_a_share(capsys, monte_carlo_csv, tmp_path):
    code, groups, err = summarize(capsys, monte_carlo_csv, "--threshold", "2.5", "--map", "tissue_sim.heart_frequency",
                                  "adaptive_force_controller.guard_threshold (sampled)", "--out", str(tmp_path / "maps"))
    assert code == 0, err
    runs = rows_of(monte_carlo_csv)
    assert len(runs) == 6 and {r["outcome"] for r in runs} >= {"ok", "safe stop"}  # some runs are marked
    png = tmp_path / "maps" / "map_tissue_sim.heart_frequency__adaptive_force_controller.guard_threshold__sampled_.png"
    assert f"wrote {png}" in err and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [g["controller"] for g in groups] == ["adaptive", "fixed"]  # the sampled columns are no groups
    for g in groups:
        mine = [r for r in runs if r["controller"] == g["controller"]]
        share = sum(r["outcome"] == "ok" and float(r[RMS]) < 2.5 for r in mine) / len(mine)
        assert float(g["share_ok_under_2.5_N"]) == share


@pytest.mark.process
@pytest.mark.parametrize("args, message", [
    (("--map", "nope", "tissue_sim.heart_frequency", "--out", "OUT"), "--map nope: not a swept column"),
    (("--map", "tissue_sim.heart_frequency", "tissue_sim.heart_frequency"), "--map needs --out DIR"),
    (("--threshold", "-1"), "--threshold must be a positive number")])
def test_bad_map_arguments_get_one_line(capsys, monte_carlo_csv, tmp_path, args, message):
    args = [str(tmp_path / "m") if a == "OUT" else a for a in args]
    try:
        code = sweep_summary.main([monte_carlo_csv, *args])
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err
