"""kb_bench refuses arguments it cannot run with before it starts anything (no test times anything)."""
import pytest

from kb_experiments import bench, bench_batch


@pytest.mark.parametrize("args, message", [
    (["--repeats", "0"], "--repeats must be >= 1"),
    (["--duration", "-1"], "duration=-1.0 is outside"),
    (["--duration", "0.0001"], "a run needs at least one period"),
])
def test_bad_arguments_are_refused_before_any_run(capsys, tmp_path, args, message):
    out = tmp_path / "BENCHMARKS.md"
    with pytest.raises(SystemExit) as exc:
        bench.main([*args, "--out", str(out)])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("args, message", [
    (["--sizes", "0"], "--sizes and --jobs must be >= 1"),
    (["--jobs", "0"], "--sizes and --jobs must be >= 1"),
    (["--duration", "-1"], "duration=-1.0 is outside"),
])
def test_kb_bench_batch_refuses_bad_arguments_before_any_run(capsys, tmp_path, args, message):
    out = tmp_path / "BENCHMARKS_BATCH.md"
    with pytest.raises(SystemExit) as exc:
        bench_batch.main([*args, "--out", str(out)])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not out.exists()
