"""kb_ablation: a parameter study spread over worker processes gives the rows one process gives."""
import pytest

from kb_bringup import ablation


def table(capsys, *args) -> list:
    assert ablation.main(["--duration", "0.3", "--only", "chosen", "k3_reference", *args]) == 0
    return capsys.readouterr().out.splitlines()


def test_two_workers_print_the_rows_of_one_in_table_order(capsys):
    one, two = table(capsys, "--jobs", "1"), table(capsys, "--jobs", "2")
    assert one == two
    assert [row.split(" | ")[0] for row in one[2:]] == ["| chosen", "| k3_reference"]
    cells = one[2].split(" | ")
    assert float(cells[2]) > 0.0 and float(cells[4]) > 0.0  # RMS errors are numbers, not a fault


def test_a_bad_jobs_count_is_refused(capsys):
    with pytest.raises(SystemExit) as exc:
        ablation.main(["--jobs", "0"])
    assert exc.value.code == 2
    assert "--jobs must be >= 1" in capsys.readouterr().err
