"""kb_ablation: a parameter study spread over worker processes gives the rows one process gives."""
import os
import signal

import pytest

from cli_calls import refused
from node_procs import BIN, children, wait_for
from kb_experiments import ablation


def table(capsys, *args) -> list:
    assert ablation.main(["--duration", "0.3", "--only", "chosen", "k3_reference", *args]) == 0
    return capsys.readouterr().out.splitlines()


@pytest.mark.process
def test_two_workers_print_the_rows_of_one_in_table_order(capsys):
    one, two = table(capsys, "--jobs", "1"), table(capsys, "--jobs", "2")
    assert one == two
    assert [row.split(" | ")[0] for row in one[2:]] == ["| chosen", "| k3_reference"]
    cells = one[2].split(" | ")
    assert float(cells[2]) > 0.0 and float(cells[4]) > 0.0  # RMS errors are numbers, not a fault


@pytest.mark.process
def test_runs_shorter_than_the_window_are_said_to_cover_the_whole_run(capsys):
    assert ablation.main(["--duration", "0.3", "--only", "chosen"]) == 0
    assert "kb_ablation: note: runs of 0.3 s are shorter than the 10 s window" in capsys.readouterr().err
    assert ablation.main(["--duration", "10", "--only", "chosen"]) == 0
    assert "note" not in capsys.readouterr().err


@pytest.mark.unit
def test_a_bad_jobs_count_is_refused(capsys):
    assert "--jobs must be >= 1" in refused(ablation.main, ["--jobs", "0"], capsys)


@pytest.mark.process
def test_ctrl_c_prints_the_variants_whose_runs_finish_and_starts_no_other(procs, group_ended):
    proc = procs.start([BIN / "kb_ablation", "--duration", "5", "--jobs", "1", "--only", "chosen", "k3_reference",
                        "slow_filter"], start_new_session=True)
    group_ended(proc.pid)
    header = [proc.stdout.readline(), proc.stdout.readline()]
    assert header[0].startswith("| variant |")
    first = proc.stdout.readline()  # chosen's two runs are done; k3_reference's fixed run is in progress
    assert first.startswith("| chosen |")
    os.killpg(proc.pid, signal.SIGINT)  # the terminal's Ctrl-C: kb_ablation and its worker
    rest, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert rest == ""  # k3_reference's adaptive run never started: no row for it
    assert "stopped by SIGINT: 1 of 3 variants printed" in err and "Traceback" not in err


@pytest.mark.process
def test_a_worker_that_dies_ends_the_table_with_a_clear_error(procs, group_ended):
    proc = procs.start([BIN / "kb_ablation", "--duration", "5", "--jobs", "1", "--only", "chosen"],
                       start_new_session=True)
    group_ended(proc.pid)
    assert proc.stdout.readline().startswith("| variant |")
    os.kill(wait_for(lambda: children(proc.pid), 30, "the ablation's worker")[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    assert "kb_ablation: error: a worker process died during run ('chosen', 'fixed')" in err
    assert "Traceback" not in err


@pytest.mark.unit
def test_a_duration_the_loop_cannot_run_is_refused_before_any_run(capsys):
    with pytest.raises(SystemExit) as exc:
        ablation.main(["--duration", "0"])
    assert exc.value.code == 2
    out, err = capsys.readouterr()
    assert "a run needs at least one period" in err and out == ""
