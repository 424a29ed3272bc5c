"""kb_bag_analyze says what happened to the safety limits: a run whose true contact force
passed force_limit, or with a foreign publisher, a squatter or a robot guard stop on /diagnostics, is never clean."""
import json

import pytest

from bag_fixtures import ERROR, diag_array, diag_status, suite_diagnostics, write_bag
from analysis_cli import cli

pytestmark = pytest.mark.process

FOREIGN = ("/d2m2/wrench_command from node /hostile (gid 010f78fd5d553c0c0000000000001403): not "
           "/adaptive_force_controller, the suite's publisher of this topic")
GUARD = "ROBOT GUARD STOP since t = 2.000 s: foreign publisher on " + FOREIGN


def analyse(tmp_path, name, **bag):
    path = write_bag(tmp_path / name, duration=5.0, **bag)
    res = cli(str(path), "--out", str(tmp_path / f"{name}_out"))
    assert res.returncode == 0, res.stderr
    report = (tmp_path / f"{name}_out" / "report.md").read_text().splitlines()
    return json.loads((tmp_path / f"{name}_out" / "metrics.json").read_text()), report


def test_a_clean_run_says_so_with_its_peak_force(tmp_path):
    m, report = analyse(tmp_path, "clean", diagnostics=suite_diagnostics(5.0))
    assert m["safety_clean"] is True and m["safety_problems"] == [] and m["foreign_publishers"] == []
    assert m["force_limit_exceeded"] is False and 2.5 < m["contact_force_max"] < 8.0
    assert report[2].startswith("Safety: clean: true contact force peak")


def test_a_true_force_past_the_limit_is_never_clean_even_without_diagnostics(tmp_path):
    m, report = analyse(tmp_path, "past", error=lambda t: 6.0 if 2.0 <= t < 2.1 else 0.0)
    assert m["force_limit_exceeded"] is True and m["contact_force_max"] > 8.0
    assert m["safety_clean"] is False
    assert report[2].startswith("**Safety: NOT CLEAN: the true contact force reached")
    assert "above force_limit 8 N" in report[2]


def test_foreign_publishers_and_the_robot_guard_on_diagnostics_are_reported_first(tmp_path):
    plant = diag_array(2_000_000_000, diag_status("d2m2_plant", ERROR, f"FOREIGN PUBLISHER {FOREIGN}; {GUARD}",
                                                  commands_clipped=7, guard=GUARD,
                                                  foreign_publisher_1=FOREIGN))
    m, report = analyse(tmp_path, "foreign", diagnostics=suite_diagnostics(5.0) + [(2_000_000_000, plant)])
    assert m["foreign_publishers"] == [FOREIGN] and m["robot_guard_stop"] == GUARD and m["commands_clipped"] == 7
    assert m["safety_clean"] is False
    assert report[2].startswith("**Safety: NOT CLEAN:") and "/hostile" in report[2] and "clipped 7" in report[2]


def test_a_squatter_that_kb_run_wrote_into_the_bag_is_never_clean(tmp_path):
    """kb_run's own status on /diagnostics, as its recorder writes it when the run watch finds a
    second node under a suite name (the run's other statuses all ok)."""
    runner = diag_array(1_000_000_000, diag_status("kb_run", ERROR, "squatter: a second node named /force_filter",
                                                   squatter_1="a second node named /force_filter"))
    m, report = analyse(tmp_path, "squatted", diagnostics=suite_diagnostics(5.0) + [(1_000_000_000, runner)])
    assert m["squatters"] == ["a second node named /force_filter"] and m["safety_clean"] is False
    assert report[2].startswith("**Safety: NOT CLEAN: squatter: a second node named /force_filter")
