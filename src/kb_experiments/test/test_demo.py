"""kb_demo: its two runs go to their own bags under --out, with the options it documents only."""
import pytest

from bag_io import custom_data

pytestmark = pytest.mark.process


def test_the_demo_writes_its_two_runs_and_report_where_it_is_told(procs, tmp_path):
    result = procs.run("kb_demo", "--engine", "inprocess", "--duration", "1.0", "--out", tmp_path)
    assert result.returncode in (0, 1), result.stderr  # 1: a 1 s run misses the paper's 45 s targets
    runs = {c: custom_data(tmp_path / f"demo_{c}")["kb.run"] for c in ("fixed", "adaptive")}
    assert {c: (r["controller"], r["engine"], r["duration"]) for c, r in runs.items()} == {
        "fixed": ("fixed", "inprocess", 1.0), "adaptive": ("adaptive", "inprocess", 1.0)}
    assert (tmp_path / "demo_report" / "comparison.md").is_file()
    assert "The paper's results through the in-process engine:" in result.stdout
    assert "kb_demo: note: runs of 1 s are shorter than the 10 s window" in result.stderr


def test_an_option_the_demo_sets_itself_is_refused(procs, tmp_path):
    result = procs.run("kb_demo", "--bag", tmp_path / "x")
    assert result.returncode == 2 and "unrecognized arguments: --bag" in result.stderr
    assert not (tmp_path / "x").exists() and "kb_run:" not in result.stdout
