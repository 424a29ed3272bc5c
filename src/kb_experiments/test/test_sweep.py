"""kb_sweep: a grid of engine runs as CSV rows; bad arguments refused before any run; a run that
raises, Ctrl-C and a worker that dies leave every finished row written and a clear message."""
import csv
import io
import os
import re
import signal
import time
from pathlib import Path

import pytest

from node_procs import BIN, CONFIG, children, wait_for
from kb_experiments import study, sweep
from kb_suite import engine
from kb_suite.scenario import make_plan

K = "adaptive_force_controller.k"
SEED = "tissue_sim.seed"


# A row of kb_sweep (the batched engine) against engine.run: runs of at most 0.3 s on the paper's tissue
# or Kelvin-Voigt (no Maxwell), whose single run moves at most 5.7e-12 of its scale when its robot is nudged by 1 ulp at every
# period (testing/ulp_growth.py); ten times that, rounded up.
ROW_RTOL = 1e-10


def sweep_main(capsys, *args) -> tuple[int, list, str]:
    """kb_sweep's exit status, its CSV rows (dicts) and its stderr."""
    try:
        code = sweep.main(list(args))
    except SystemExit as exc:  # argparse's refusals
        code = exc.code
    out, err = capsys.readouterr()
    return code, list(csv.DictReader(io.StringIO(out))), err


def without_wall(rows) -> list:
    return sorted((tuple(v for k, v in r.items() if k != "wall_s") for r in rows), key=lambda r: int(r[0]))


def assert_same_study(got, want):
    """The same runs, draws and outcomes; each figure within ROW_RTOL: how the runs are cut into
    blocks depends on --jobs, and a block of fewer than study.MIN_BATCH runs goes run by run."""
    got, want = without_wall(got), without_wall(want)  # sorted by run
    assert [r[0] for r in got] == [r[0] for r in want]
    for a, b in zip(got, want):
        for x, y in zip(a, b):
            assert x == y or float(x) == pytest.approx(float(y), rel=ROW_RTOL, abs=0.0), (a, b)


@pytest.mark.simd
@pytest.mark.process
def test_a_grid_gives_one_row_per_combination_whatever_the_number_of_workers(capsys):
    args = ("--param", K, "0.25", "0.5", "--param", SEED, "1", "2", "--duration", "0.3", "--quiet")
    code, rows, err = sweep_main(capsys, *args, "--jobs", "2")
    assert code == 0, err
    assert sorted((int(r["run"]), r[K], r[SEED]) for r in rows) == [
        (0, "0.25", "1"), (1, "0.25", "2"), (2, "0.5", "1"), (3, "0.5", "2")]  # the last --param varies fastest
    assert {r["outcome"] for r in rows} == {"ok"}
    assert "4 runs" in err and "4 ok" in err
    code_1, rows_1, _ = sweep_main(capsys, *args, "--jobs", "1")
    assert code_1 == 0 and without_wall(rows_1) == without_wall(rows)
    by_run = {int(r["run"]): r for r in rows}
    assert by_run[0]["force_error_rms_window_N"] != by_run[1]["force_error_rms_window_N"]  # the seed reaches the tissue
    direct = study.summarize(engine.run(make_plan("paper", duration=0.3, changes={
        "adaptive_force_controller": {"k": 0.5}, "tissue_sim": {"seed": 2}}).values, 0.3))
    assert float(by_run[3]["force_error_rms_window_N"]) == pytest.approx(direct.rms_error, rel=ROW_RTOL)  # the batch
    assert float(by_run[3]["theta_hat_3"]) == pytest.approx(direct.theta_hat[2], rel=ROW_RTOL)


@pytest.mark.simd
@pytest.mark.process
def test_a_shared_parameter_is_set_on_every_node_that_has_it(capsys):
    code, rows, err = sweep_main(capsys, "--param", "control_rate", "500.0", "--duration", "0.3", "--quiet")
    assert code == 0, err
    assert rows[0]["control_rate"] == "500.0" and rows[0]["outcome"] == "ok"
    plan = make_plan("paper", changes={n: {"control_rate": 500.0} for n in (
        "d2m2_plant", "tissue_sim", "force_filter", "adaptive_force_controller")}, duration=0.3)
    direct = study.summarize(engine.run(plan.values, 0.3))
    assert float(rows[0]["force_error_rms_window_N"]) == pytest.approx(direct.rms_error, rel=ROW_RTOL)


@pytest.mark.simd
@pytest.mark.process
def test_a_tissue_models_dotted_parameter_is_swept_on_its_node(capsys):
    name = "tissue_sim.kelvin_voigt.stiffness"
    code, rows, err = sweep_main(capsys, "--param", "tissue_sim.model", "kelvin_voigt", "--param", name, "60.0", "140.0",
                                 "--duration", "0.3", "--quiet", "--jobs", "1")
    assert code == 0, err
    by_run = {int(r["run"]): r for r in rows}
    assert [by_run[i][name] for i in (0, 1)] == ["60.0", "140.0"]
    direct = study.summarize(engine.run(make_plan("paper", duration=0.3, changes={
        "tissue_sim": {"model": "kelvin_voigt", "kelvin_voigt.stiffness": 140.0}}).values, 0.3))
    assert float(by_run[1]["max_abs_f_e_N"]) == pytest.approx(direct.max_abs_f_e, rel=ROW_RTOL)
    assert by_run[0]["max_abs_f_e_N"] != by_run[1]["max_abs_f_e_N"]  # the stiffness reaches the tissue


@pytest.mark.unit
@pytest.mark.parametrize("args, message", [
    (("--param", "nobody.k", "1.0"), "no node of the suite is called 'nobody'"),
    (("--param", "adaptive_force_controller.kk", "1.0"), "has no parameter 'kk'"),
    (("--param", K, "fast"), "k='fast' is not a number"),
    (("--param", SEED, "1.5"), "seed='1.5' is not an integer"),
    (("--param", K, "0.5", "-1.0"), "--param adaptive_force_controller.k: k=-1.0 is outside [0.0, 100.0]"),
    (("--param", K, "nan"), "must be finite"),
    (("--param", "adaptive_force_controller.regressor", "printed"), "is not one of ['reference', 'sliding']"),
    (("--param", "d2m2_plant.control_rate", "500.0"), "give it without a node, --param control_rate"),
    (("--param", "seed", "1"), "give 'seed' as NODE.seed (tissue_sim.seed)"),
    (("--param", "kelvin_voigt.stiffness", "1"),
     "give 'kelvin_voigt.stiffness' as NODE.kelvin_voigt.stiffness (tissue_sim.kelvin_voigt.stiffness)"),
    (("--param", "tissue_sim.kelvin_voigt.stiff", "1"), "node tissue_sim has no parameter 'kelvin_voigt.stiff'"),
    (("--param", "d2m2_plant.duration", "1.0"), "the run length is --duration"),
    (("--param", "adaptive_force_controller.stale_periods", "1", "100"), "it acts in real time only"),
    (("--param", "force_filter.autostart", "true", "false"), "the engine has no lifecycle"),
    (("--param", "frame_id", "map"), "it names the messages' frame only"),
    (("--param", "d2m2_plant.command_timeout", "0.1"), "the node pipeline's wall-clock watchdog"),
    (("--param", SEED, "1", "--duration", "0.0004"), "a run needs at least one period"),
    (("--param", SEED, "1", "--window", "0"), "--window must be > 0"),
    (("--param", "tissue_sim.motion_csv", "/no/such.csv"),
     "motion_csv: cannot read motion CSV /no/such.csv: [Errno 2] No such file or directory: '/no/such.csv' "
     "(node tissue_sim, with the values given on the command line)"),
    (("--param", "d2m2_plant.initial_tip_position", "0.4"), "is a list: set it in a scenario file"),
    (("--param", K, "1.0", "--param", K, "2.0"), "given twice"),
    (("--param", K), "--param needs a name and at least one value"),
    (("--param", "adaptive_force_controller.L1", "1.0", "--controller", "fixed"), "the fixed controller does not adapt (L1"),
    (("--param", K, "1.0", "--jobs", "0"), "--jobs must be >= 1"),
    (("--param", K, "1.0", "--scenario", "no_such_scenario"), "unknown scenario 'no_such_scenario'"),
])
def test_bad_arguments_are_refused_before_any_run(capsys, args, message):
    code, rows, err = sweep_main(capsys, *args)
    assert code == 2
    assert message in err and "Traceback" not in err
    assert "paper.yaml" not in err  # a command-line value is not blamed on the scenario file
    assert rows == []  # not even a header: nothing ran


@pytest.mark.process
def test_a_run_that_raises_is_a_row_with_outcome_error_and_the_study_goes_on(capsys, tmp_path):
    scenario = tmp_path / "out_of_reach.yaml"
    text = (CONFIG / "paper.yaml").read_text()
    scenario.write_text(text.replace("initial_tip_position: [0.4, 0.0, 0.15]", "initial_tip_position: [0.9, 0.0, 0.9]"))
    code, rows, err = sweep_main(capsys, "--scenario", str(scenario), "--param", SEED, "1", "2", "--duration", "0.3")
    assert code == 1
    assert [r["outcome"] for r in rows] == ["error", "error"]
    assert all("IK did not converge" in r["detail"] for r in rows)
    assert "kb_sweep: error in run 0: ValueError: working_pose" in err and "Traceback" not in err


def _started_sweep(procs, n_runs: int, group_ended):
    """kb_sweep of n_runs 5 s runs on one worker, one run a block, in a process group of its own (as a shell job)."""
    proc = procs.start([BIN / "kb_sweep", "--param", SEED, *map(str, range(1, n_runs + 1)), "--duration", "5",
                        "--jobs", "1", "--block", "1"], start_new_session=True)
    group_ended(proc.pid)
    header = proc.stdout.readline()
    assert header.startswith("run,scenario,controller,duration_s,window_s,tissue_sim.seed,outcome")
    first = proc.stdout.readline()  # the first run's row: the second run is in progress
    assert first.startswith("0,paper,kb_identified,5.0,5.0,1,ok,")  # the scenario's law
    return proc, header + first


@pytest.mark.process
def test_ctrl_c_writes_the_run_in_progress_and_starts_no_other(procs, group_ended):
    proc, out = _started_sweep(procs, 6, group_ended)
    os.killpg(proc.pid, signal.SIGINT)  # the terminal's Ctrl-C: the sweep and its worker
    rest, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    rows = list(csv.DictReader(io.StringIO(out + rest)))
    assert [r["run"] for r in rows] == ["0", "1"]  # the run in progress finished and was written
    assert all(r["outcome"] == "ok" and r["wall_s"] for r in rows)
    assert "stopped by SIGINT: 2 of 6 runs written" in err and "Traceback" not in err


@pytest.mark.process
def test_a_worker_that_dies_ends_the_study_with_a_clear_error_and_keeps_the_rows(procs, group_ended):
    proc, out = _started_sweep(procs, 4, group_ended)
    workers = wait_for(lambda: children(proc.pid), 30, "the sweep's worker process")
    os.kill(workers[0], signal.SIGKILL)
    rest, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    assert "kb_sweep: error: a worker process died during run" in err and "Traceback" not in err
    rows = list(csv.DictReader(io.StringIO(out + rest)))
    assert rows[0]["run"] == "0" and rows[0]["outcome"] == "ok"


@pytest.mark.process
def test_negative_values_in_any_notation_are_values_not_options(capsys):
    code, rows, err = sweep_main(capsys, "--param", "force_reference.offset", "-1e-1", "-.5", "--duration", "0.01",
                                 "--quiet")
    assert code == 0, err
    assert sorted(r["force_reference.offset"] for r in rows) == ["-0.1", "-0.5"]
    assert {r["scenario"] for r in rows} == {"paper"} and {r["duration_s"] for r in rows} == {"0.01"}


@pytest.mark.process
def test_a_run_shorter_than_the_window_is_said_to_cover_the_whole_run(capsys):
    code, rows, err = sweep_main(capsys, "--param", SEED, "1", "--duration", "0.2", "--window", "0.1")
    assert code == 0 and "note" not in err
    code, rows, err = sweep_main(capsys, "--param", SEED, "1", "--duration", "0.2")
    assert code == 0 and "runs of 0.2 s are shorter than the 10 s window" in err
    assert rows[0]["window_s"] == "0.2"  # the window the figures cover


@pytest.mark.process
def test_a_stop_signal_after_the_last_run_has_started_is_no_stop():
    results = []
    for key, value in study.spread(abs, {0: (-1,)}, 1):
        os.kill(os.getpid(), signal.SIGINT)  # while the caller handles the last result
        results.append((key, value))
    assert results == [(0, 1)]


@pytest.mark.process
def test_ctrl_c_starts_no_other_run_and_yields_those_in_progress():
    results = []
    with pytest.raises(study.Stopped) as stop:
        for key, value in study.spread(abs, {i: (-i,) for i in range(5)}, 1):
            if not results:
                os.kill(os.getpid(), signal.SIGINT)
            results.append((key, value))
    assert stop.value.signum == signal.SIGINT
    assert results == [(0, 0), (1, 1)]  # run 1 had started when run 0 was handed over


SLEEPS = {0: (0,), 1: (60,), 2: (0,)}  # time.sleep's: run 1 is in progress for a minute once run 0 is handed over


@pytest.mark.process
def test_sigterm_ends_the_run_in_progress_at_once_and_keeps_those_handed_over():
    results = []
    with pytest.raises(study.Stopped) as stop:
        for key, value in study.spread(time.sleep, SLEEPS, 1):
            os.kill(os.getpid(), signal.SIGTERM)  # as a batch scheduler sends it: the minute's run is cut
            results.append(key)
    assert (stop.value.signum, stop.value.cut) == (signal.SIGTERM, 1)
    assert results == [0]


@pytest.mark.process
def test_a_second_ctrl_c_ends_the_run_in_progress_at_once():
    results = []
    with pytest.raises(study.Stopped) as stop:
        for key, value in study.spread(time.sleep, SLEEPS, 1):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.2)  # the first handled before the second comes (two at once are one)
            os.kill(os.getpid(), signal.SIGINT)
            results.append(key)
    assert (stop.value.signum, stop.value.cut) == (signal.SIGINT, 1)
    assert results == [0]


@pytest.mark.process
def test_sigterm_ends_the_run_in_progress_keeps_the_rows_written_and_leaves_no_worker(procs, group_ended):
    proc, out = _started_sweep(procs, 6, group_ended)
    workers = wait_for(lambda: children(proc.pid), 30, "the sweep's worker process")
    proc.send_signal(signal.SIGTERM)  # as a batch scheduler sends it: to kb_sweep alone
    rest, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert [r["run"] for r in csv.DictReader(io.StringIO(out + rest))] == ["0"]  # run 1's 5 s were cut
    assert "stopped by SIGTERM: 1 of 6 runs written; 1 task(s) in progress ended unfinished" in err
    wait_for(lambda: not any(Path(f"/proc/{w}").exists() for w in workers), 30, "the workers to end")


@pytest.mark.process
def test_a_killed_sweep_leaves_no_worker(procs, group_ended):
    proc, _ = _started_sweep(procs, 4, group_ended)
    workers = wait_for(lambda: children(proc.pid), 30, "the sweep's worker process")
    proc.kill()
    proc.wait(30)
    wait_for(lambda: not any(Path(f"/proc/{w}").exists() for w in workers), 30, "the workers to end with it")


@pytest.mark.process
def test_a_closed_stdout_stops_the_study_quietly(procs, group_ended):
    proc, _ = _started_sweep(procs, 4, group_ended)
    proc.stdout.close()  # as `kb_sweep ... | head -2` does after two lines
    err = proc.stderr.read()
    assert proc.wait(60) == 141, err
    assert "kb_sweep: stdout was closed" in err and "Traceback" not in err


@pytest.mark.simd
@pytest.mark.process
def test_a_monte_carlo_study_draws_each_sampled_value_in_its_bounds_paired_and_seeded(capsys):
    args = ("--sample", "tissue_sim.heart_frequency", "0.8", "2.0", "--sample", "d2m2_plant.command_delay", "0", "2",
            "--param", SEED, "1", "2", "--runs", "3", "--sample-seed", "5", "--controller", "adaptive", "fixed",
            "--duration", "0.05", "--quiet")
    code, rows, err = sweep_main(capsys, *args, "--jobs", "2")
    assert code == 0, err
    assert len(rows) == 2 * 3 * 2 and {r["outcome"] for r in rows} == {"ok"}
    heart, delay = "tissue_sim.heart_frequency (sampled)", "d2m2_plant.command_delay (sampled)"
    by_run = {int(r["run"]): r for r in rows}
    for i in range(0, 12, 2):  # each draw with both controllers, the same values
        a, f = by_run[i], by_run[i + 1]
        assert (a["controller"], f["controller"]) == ("adaptive", "fixed") and (a[heart], a[delay]) == (f[heart], f[delay])
        assert 0.8 <= float(a[heart]) <= 2.0 and a[delay] in ("0", "1", "2")
    assert len({by_run[i][heart] for i in by_run}) == 6
    _, again, _ = sweep_main(capsys, *args, "--jobs", "1")  # one block of 12 runs, batched; with 2, run by run
    assert_same_study(again, rows)  # the same study whatever the workers
    _, other, _ = sweep_main(capsys, *args[:-5], "--sample-seed", "6", *args[-4:], "--jobs", "1")
    assert {r[heart] for r in other} != {r[heart] for r in rows}
    plan = make_plan("paper", "fixed", duration=0.05, changes={
        "tissue_sim": {"heart_frequency": float(by_run[3][heart]), "seed": int(by_run[3][SEED])},
        "d2m2_plant": {"command_delay": int(by_run[3][delay])}})
    direct = study.summarize(engine.run(plan.values, 0.05))
    assert float(by_run[3]["force_error_rms_window_N"]) == pytest.approx(direct.rms_error, rel=ROW_RTOL)


@pytest.mark.unit
@pytest.mark.parametrize("args, message", [
    (("--sample", "tissue_sim.model", "a", "b"), "only a number can be sampled"),
    (("--sample", K, "2.0", "1.0"), "LO 2.0 is above HI 1.0"),
    (("--sample", K, "0.0", "1000.0"), "outside [0.0, 100.0]"),
    (("--sample", K, "0.1", "1.0", "--param", K, "0.5"), "given twice"),
    (("--sample", K, "0.1", "1.0", "--runs", "0"), "--runs must be >= 1"),
    (("--duration", "1.0",), "give at least one --param or --sample")])
def test_bad_samples_are_refused_before_any_run(capsys, args, message):
    code, rows, err = sweep_main(capsys, *args)
    assert code == 2 and message in err and "Traceback" not in err and rows == []


@pytest.mark.process
def test_end_at_safe_stop_ends_the_run_at_the_latch(capsys):
    # a guard threshold below the paper run's 3-4 m/s² and no gain step: the safe stop at once (a force
    # limit below Fd's peak is refused)
    stop_soon = {"guard_threshold": 0.5, "guard_steps": 0}
    args = (*(a for k, v in stop_soon.items() for a in ("--param", f"adaptive_force_controller.{k}", str(v))),
            "--controller", "adaptive", "--duration", "1.0", "--quiet")
    _, whole, _ = sweep_main(capsys, *args)
    _, ended, _ = sweep_main(capsys, *args, "--end-at-safe-stop")
    assert whole[0]["outcome"] == ended[0]["outcome"] == "safe stop"
    assert whole[0]["safe_stop_at_s"] == ended[0]["safe_stop_at_s"] and float(ended[0]["safe_stop_at_s"]) < 1.0
    values = make_plan("paper", "adaptive", duration=1.0, changes={"adaptive_force_controller": stop_soon}).values
    loop = engine.Loop(values)
    trace = engine.run(values, 1.0, until=lambda: loop.controller.safety.stopped, loop=loop)
    assert trace.t[-1] == trace.safe_stop_at == float(ended[0]["safe_stop_at_s"])  # no period after the latch


@pytest.mark.process
def test_end_at_safe_stop_also_ends_the_run_at_the_robot_guards_stop(capsys):
    # the robot's contact-force limit at 1 N: the paper run's force, rising from 0 toward Fd(0) = 3 N,
    # trips the guard's prediction early in the run (0.122 s)
    args = ("--param", "d2m2_plant.contact_force_limit", "1.0", "--controller", "adaptive", "--duration", "0.5",
            "--quiet")
    _, whole, _ = sweep_main(capsys, *args)
    _, ended, _ = sweep_main(capsys, *args, "--end-at-safe-stop")
    assert whole[0]["outcome"] == ended[0]["outcome"] == "safe stop"
    stop_at = float(re.match(r"ROBOT GUARD STOP since t = ([\d.]+) s", ended[0]["detail"]).group(1))
    values = make_plan("paper", "adaptive", duration=0.5, changes={"d2m2_plant": {"contact_force_limit": 1.0}}).values
    loop = engine.Loop(values)
    trace = engine.run(values, 0.5, until=lambda: loop.plant.guard.stopped, loop=loop)
    assert stop_at < 0.4 and trace.t[-1] == pytest.approx(stop_at, abs=1.5e-3)  # the trace ends at the guard's latch
    assert float(ended[0]["theta_hat_1"]) == trace.theta_hat[-1][0] != float(whole[0]["theta_hat_1"])  # θ̂ stops there


@pytest.mark.unit
@pytest.mark.parametrize("args, message", [
    (("--sample", K, "0.1", "1.0", "--runs", "10000000"),
     "the study is 10000000 runs (1 grid point(s) x --runs 10000000 x 1 controller(s)), past the limit of 100000 "
     "(kb_sweep.MAX_RUNS); give --large to run it"),
    (("--param", K, *[str(0.1 * i) for i in range(1, 101)], "--param", SEED, *map(str, range(1001))),
     "the study is 100100 runs (100100 grid point(s) x --runs 1 x 1 controller(s)), past the limit of 100000"),
])
def test_a_study_past_the_run_limit_is_refused_before_it_is_planned(capsys, args, message):
    code, rows, err = sweep_main(capsys, *args)
    assert code == 2 and len(err.strip().splitlines()) == 1 and err.startswith(f"kb_sweep: error: {message}"), err
    assert rows == []


@pytest.mark.process
def test_a_study_says_its_size_as_its_runs_start(capsys):
    code, _, err = sweep_main(capsys, "--param", SEED, "1", "2", "--duration", "0.01", "--jobs", "1")
    assert code == 0, err
    assert err.splitlines()[0] == "kb_sweep: planned 2 runs; starting them on 1 worker process(es)"


@pytest.mark.process
def test_jobs_past_the_cores_are_capped_and_sigterm_ends_the_study_and_its_workers(procs, group_ended):
    proc = procs.start([BIN / "kb_sweep", "--param", SEED, *map(str, range(1, 7)), "--duration", "3", "--jobs", "100000",
                        "--block", "1"], start_new_session=True)
    group_ended(proc.pid)
    header, first = proc.stdout.readline(), proc.stdout.readline()  # a run's row: others are in progress
    assert re.match(r"\d,paper,", first), header + first
    workers = children(proc.pid)
    assert 0 < len(workers) <= study.cores()  # not 100000: the pool is capped at the cores
    proc.send_signal(signal.SIGTERM)  # the runs in progress end now, unwritten
    rest, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert f"kb_sweep: --jobs 100000 capped at {study.cores()}, the cores this process may run on" in err
    assert re.search(r"stopped by SIGTERM: \d of 6 runs written; \d task\(s\) in progress ended unfinished", err), err
    rows = list(csv.DictReader(io.StringIO(header + first + rest)))
    assert len(rows) >= 1 and all(r["outcome"] == "ok" for r in rows)  # every row written is kept
    wait_for(lambda: not any(Path(f"/proc/{w}").exists() for w in workers), 30, "the workers to end")
