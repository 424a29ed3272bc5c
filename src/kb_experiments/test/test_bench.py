"""kb_bench, kb_bench_batch and kb_bench_realtime refuse arguments it cannot run with before it starts anything (no test times anything)."""
import pytest
from cli_calls import refused

from kb_experiments import bench, bench_batch, bench_realtime

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("main, out_name, args, message", [
    (bench.main, "BENCHMARKS.md", ["--repeats", "0"], "--repeats must be >= 1"),
    (bench.main, "BENCHMARKS.md", ["--duration", "-1"], "duration=-1.0 is outside"),
    (bench.main, "BENCHMARKS.md", ["--duration", "0.0001"], "a run needs at least one period"),
    (bench_batch.main, "BENCHMARKS_BATCH.md", ["--sizes", "0"], "--sizes and --jobs must be >= 1"),
    (bench_batch.main, "BENCHMARKS_BATCH.md", ["--jobs", "0"], "--sizes and --jobs must be >= 1"),
    (bench_batch.main, "BENCHMARKS_BATCH.md", ["--duration", "-1"], "duration=-1.0 is outside"),
])
def test_bad_arguments_are_refused_before_any_run(capsys, tmp_path, main, out_name, args, message):
    """kb_bench and kb_bench_batch: exit 2 with the reason, and no report written."""
    out = tmp_path / out_name
    with pytest.raises(SystemExit) as exc:
        main([*args, "--out", str(out)])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_a_realtime_bench_too_short_for_its_force_window_is_refused(capsys):
    assert "--duration must be at least 11 s" in refused(bench_realtime.main, ["--duration", "5"], capsys)
