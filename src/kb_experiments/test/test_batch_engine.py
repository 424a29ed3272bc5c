"""The batched engine: each run of a block ends as the single-run engine's run would, whatever the
others do (ok, safe stop, robot guard stop, filter fault, error, unstable), in its own structure's block."""
import csv
import io
import math

import numpy as np
import pytest
from batch_equal import assert_close, gap
from ulp_growth import TIMES, nudged_every_period

from node_procs import CONFIG
from kb_experiments import study, sweep
from kb_suite import batch_engine, batch_twins
from kb_suite.batch_summary import RunEnd
from kb_suite.scenario import make_plan
from kb_tissue_sim import tissue_models
from kb_tissue_sim.tissue_models.kelvin_boltzmann import KelvinBoltzmann

DURATION = 0.3
STOP_SOON = {"guard_threshold": 0.5, "guard_steps": 0}  # the oscillation guard's safe stop early in the run
RUNS = {  # name: changes of the paper scenario
    "ok": {"tissue_sim": {"seed": 3}},
    "ok, other gains": {"adaptive_force_controller": {"k": 0.4, "a": 0.6}, "tissue_sim": {"seed": 4}},
    "safe stop": {"adaptive_force_controller": STOP_SOON},
    "fault": {"tissue_sim": {"sensor_dropout": [0.1, 0.2]}},  # more than max_coast readings in a row
    "fault at the first period": {"tissue_sim": {"sensor_dropout": [0.0, 1.0]}, "force_filter": {"max_coast": 0}},
    "coasting, no fault": {"tissue_sim": {"sensor_dropout": [0.1, 0.103]}},
    "robot guard": {"d2m2_plant": {"contact_force_limit": 1.0, "guard_release_force": 0.4}},
    "error": {"d2m2_plant": {"initial_tip_position": [0.9, 0.0, 0.9]}},  # out of reach: the IK raises
}


def values(changes, controller="adaptive"):
    return make_plan("paper", controller, duration=DURATION, changes=changes).values


def single(v, window=study.LAST_S, end_at_safe_stop=False):
    return study.summarize_run(v, DURATION, window, end_at_safe_stop)[0]


def single_within(v, window=study.LAST_S, end_at_safe_stop=False) -> tuple:
    """The single run's summary and the tolerance of its batched run: TIMES the gap the single run
    opens when its robot is nudged by 1 ulp at every period (testing/ulp_growth.py)."""
    want = single(v, window, end_at_safe_stop)
    with nudged_every_period():
        nudged = single(v, window, end_at_safe_stop)
    return want, TIMES * max(gap(a, b) for a, b in zip(figures(nudged), figures(want)))


def figures(s: study.Summary) -> tuple:
    return (s.rms_error, s.peak_error, s.max_abs_f_e, s.max_abs_u, *s.theta_hat, s.safe_stop_at)


def batch(vs, window=study.LAST_S, end_at_safe_stop=False, twins=batch_twins.TWINS):
    ends = batch_engine.run_block(vs, DURATION, [window] * len(vs), end_at_safe_stop, twins)
    return [study.summarize_end(end) for end in ends]


def assert_same(a: study.Summary, b: tuple):
    """a batched run's summary a against (its single run's summary, the tolerance) b (single_within)."""
    b, rtol = b
    assert (a.outcome, a.detail) == (b.outcome, b.detail)
    for name, x, y in zip(("rms_error", "peak_error", "max_abs_f_e", "max_abs_u", "theta_hat_1", "theta_hat_2",
                           "theta_hat_3", "safe_stop_at"), figures(a), figures(b)):
        assert_close(x, y, name, rtol)


@pytest.mark.simd
@pytest.mark.unit
@pytest.mark.parametrize("end_at_safe_stop", [False, True])
def test_each_run_of_a_mixed_block_ends_as_its_single_run(end_at_safe_stop):
    vs = [values(c) for c in RUNS.values()]
    expected = [single_within(v, 0.1, end_at_safe_stop) for v in vs]
    outcomes = {name: s.outcome for name, (s, _) in zip(RUNS, expected)}
    assert outcomes == {"ok": "ok", "ok, other gains": "ok", "safe stop": "safe stop", "fault": "fault",
                        "fault at the first period": "fault", "coasting, no fault": "ok",
                        "robot guard": "safe stop", "error": "error"}
    for got, want in zip(batch(vs, 0.1, end_at_safe_stop), expected):
        assert_same(got, want)


@pytest.mark.simd
@pytest.mark.unit
def test_a_block_of_sampled_tissue_filter_runs_ends_as_its_single_runs():
    """The sampled mode behind a 30 Hz tracker: each run corrects at its own new samples."""
    vs = [values({"tissue_sim": {"tracking_rate": 30.0, "seed": seed},
                  "adaptive_force_controller": {"tissue_filter_mode": "sampled", "tissue_filter_bandwidth": hz}})
          for seed, hz in ((3, 10.0), (4, 20.0))]
    assert len({batch_engine.structure(v) for v in vs}) == 1
    for got, want in zip(batch(vs, 0.1), [single_within(v, 0.1) for v in vs]):
        assert_same(got, want)


@pytest.mark.simd
@pytest.mark.unit
def test_a_block_of_harmonic_estimator_runs_on_varying_hearts_ends_as_its_single_runs():
    """The harmonic estimator (run by run) behind a late, noisy 30 Hz camera, on hearts of their own
    seeded variability (the tissue's motion run by run), in one block; a metronome's run is of
    another structure."""
    vs = [values({"tissue_sim": {"tracking_rate": 30.0, "tracking_delay": 0.04, "tracking_noise": 1e-4, "seed": seed,
                                 "heart_rate_variability": hrv, "respiration_variability": 0.1},
                  "adaptive_force_controller": {"tissue_filter_mode": "harmonic"}})
          for seed, hrv in ((3, 0.05), (4, 0.08))]
    assert len({batch_engine.structure(v) for v in vs}) == 1
    metronome = values({"tissue_sim": {"tracking_rate": 30.0}, "adaptive_force_controller": {"tissue_filter_mode":
                                                                                            "harmonic"}})
    assert batch_engine.structure(metronome) != batch_engine.structure(vs[0])
    for got, want in zip(batch(vs, 0.1), [single_within(v, 0.1) for v in vs]):
        assert_same(got, want)


class Exploding(KelvinBoltzmann):
    """Kelvin-Boltzmann tissue whose force turns NaN above 1.5 N when its alpha is above 0.06 s
    (the marked runs only)."""

    def step(self, f_e, drive_0, drive_1, dt):
        return math.nan if self.alpha > 0.06 and f_e > 1.5 else super().step(f_e, drive_0, drive_1, dt)


@pytest.mark.simd
@pytest.mark.unit
def test_a_run_gone_nan_ends_as_its_single_run_and_the_others_go_on(monkeypatch):
    """A NaN force is no limit's trip: the controller's non-finite command latches the safe stop
    (with NaN figures); the "unstable" outcome a finite force above 100 N would give is the robot
    guard's stop first (its limit is at most 100 N), so no parameter reaches it: the rule is below."""
    monkeypatch.setitem(tissue_models.CLASSES, "kelvin_boltzmann", Exploding)
    changes = {"force_filter": {"max_coast": 1000}}
    vs = [values({**changes, "tissue_sim": {"alpha": alpha, "seed": 2}}) for alpha in (0.0567, 0.07, 0.0567)]
    expected = [single_within(v) for v in vs]
    assert [s.outcome for s, _ in expected] == ["ok", "safe stop", "ok"]
    assert math.isnan(expected[1][0].max_abs_f_e)
    per_run_tissue = {k: v for k, v in batch_twins.TWINS.items() if k != "tissue"}  # its own model: as the single
    for got, want in zip(batch(vs, twins=per_run_tissue), expected):
        assert_same(got, want)


@pytest.mark.unit
def test_a_batched_run_is_judged_by_the_single_runs_rules():
    theta = (0.1, 0.2, 0.3)
    assert study.summarize_end(RunEnd(3, max_abs_f_e=150.0, max_abs_u=1.0, theta_hat=theta)) == study.Summary(
        "unstable", "max |Fe| 150 N", max_abs_f_e=150.0, max_abs_u=1.0, theta_hat=theta)
    assert study.summarize_end(RunEnd(0, fault="force_filter at t = 0.000 s: x")) == study.Summary(
        "fault", "force_filter at t = 0.000 s: x")
    assert study.summarize_end(RunEnd(3, error="ValueError: y", fault="z")) == study.Summary("error", "ValueError: y")
    ok = study.summarize_end(RunEnd(3, max_abs_f_e=1.0, max_abs_u=2.0, theta_hat=theta, rms_error=0.5, peak_error=0.7))
    assert (ok.outcome, ok.rms_error, ok.peak_error) == ("ok", 0.5, 0.7)


@pytest.mark.simd
@pytest.mark.unit
def test_a_study_is_grouped_into_blocks_of_one_structure_in_run_order():
    paper = values({})
    runs = [(values(c, controller), DURATION, 10.0, False) for c, controller in (
        ({"tissue_sim": {"seed": 1}}, "adaptive"), ({"tissue_sim": {"model": "maxwell"}}, "adaptive"),
        ({"tissue_sim": {"seed": 2}}, "adaptive"), ({"tissue_sim": {"seed": 3}}, "fixed"),
        ({"d2m2_plant": {"command_delay": 2}}, "adaptive"), ({"tissue_sim": {"seed": 5}}, "adaptive"))]
    assert batch_engine.structure(paper) == batch_engine.structure(runs[0][0])
    # the fixed controller is the law kb_fixed (read-only `law`: a structure of its own), not other gains
    assert batch_engine.blocks(runs, 2) == [[0, 2], [5], [1], [3], [4]]
    got = study.summarize_block(runs)
    for (summary, wall), run in zip(got, runs):
        assert_same(summary, single_within(run[0], run[2]))
        assert wall > 0


PLANT = batch_twins.TWINS["plant"]


class Raising:
    """A plant twin that raises in its tenth period, for the whole block (as a vectorised solve would)."""

    def __init__(self, objects, values):
        self.twin, self.periods = PLANT(objects, values), 0

    def __getattr__(self, name):
        return getattr(self.twin, name)

    def advance(self, wrench, f_contact):
        self.periods += 1
        if self.periods == 10:
            raise np.linalg.LinAlgError("not positive definite")
        self.twin.advance(wrench, f_contact)


@pytest.mark.simd
@pytest.mark.unit
def test_a_block_whose_twin_raises_is_run_again_run_by_run(monkeypatch):
    runs = [(values({"tissue_sim": {"seed": s}}), DURATION, 10.0, False) for s in (1, 2)]
    expected = [single_within(run[0]) for run in runs]
    monkeypatch.setitem(batch_twins.TWINS, "plant", Raising)
    for (got, _), want in zip(study.summarize_block(runs), expected):
        assert_same(got, want)


@pytest.mark.unit
def test_keep_drops_runs_and_keeps_the_others_in_the_order_given():
    vs = [values({"tissue_sim": {"seed": s}}) for s in (1, 2, 3)]
    loops = [batch_engine.engine.Loop(v) for v in vs]
    loop = batch_engine.BatchLoop(loops, vs, twins={})
    before = loop.plant.q
    loop.keep(np.array([2, 0]))
    assert np.array_equal(loop.plant.q, before[[2, 0]])
    assert [p is q for p, q in zip(loop.plant.objects, (loops[2].plant, loops[0].plant))] == [True, True]


# The grid's runs are 0.3 s paper-tissue (Kelvin-Boltzmann) runs, as the mixed block's: nudged by 1 ulp
# at every period, such a run moves at most 5.7e-12 of its scale (single_within), so TIMES that, rounded up.
CSV_RTOL = 1e-10


def _sweep(capsys, *args) -> list:
    assert sweep.main([*args, "--quiet"]) == 0
    return sorted(csv.DictReader(io.StringIO(capsys.readouterr().out)), key=lambda r: int(r["run"]))


@pytest.mark.simd
@pytest.mark.process
def test_kb_sweep_gives_the_in_process_rows_through_the_batch(capsys, tmp_path):
    """A grid of every outcome but error over two workers, its blocks cut small: the same rows."""
    scenario = tmp_path / "dropout.yaml"
    text = (CONFIG / "paper.yaml").read_text()
    scenario.write_text(text.replace("tissue_sim:\n  ros__parameters:\n",
                                     "tissue_sim:\n  ros__parameters:\n    sensor_dropout: [0.25, 1.0]\n"))
    args = ("--scenario", str(scenario), "--param", "adaptive_force_controller.guard_threshold", "0.5", "8.0",
            "--param", "d2m2_plant.contact_force_limit", "1.0", "8.2", "--param", "force_filter.max_coast", "5", "100",
            "--duration", str(DURATION), "--jobs", "2")
    batched = _sweep(capsys, *args, "--block", "3")
    single_rows = _sweep(capsys, *args, "--engine", "inprocess")
    assert {r["outcome"] for r in single_rows} == {"ok", "safe stop", "fault"}
    for got, want in zip(batched, single_rows):
        assert got.keys() == want.keys()
        for name in set(got) - {"wall_s"}:
            if got[name] != want[name]:
                assert_close(float(got[name]), float(want[name]), name, CSV_RTOL)


@pytest.mark.unit
@pytest.mark.parametrize("args, message", [(("--block", "0"), "--block must be >= 1"),
                                           (("--engine", "gpu"), "invalid choice: 'gpu'")])
def test_kb_sweep_refuses_a_bad_engine_or_block_before_any_run(capsys, args, message):
    with pytest.raises(SystemExit) as exc:
        sweep.main(["--param", "tissue_sim.seed", "1", *args])
    assert exc.value.code == 2 and message in capsys.readouterr().err


@pytest.mark.simd
@pytest.mark.unit
def test_a_structure_of_fewer_runs_than_min_batch_runs_run_by_run_with_the_same_rows(monkeypatch):
    runs = [(values({"tissue_sim": {"seed": s}}), DURATION, 10.0, False) for s in (1, 2, 3)]
    runs.append((values({"tissue_sim": {"model": "maxwell"}}), DURATION, 10.0, False))
    batched, run_block = [], batch_engine.run_block
    monkeypatch.setattr(batch_engine, "run_block", lambda vs, *a: batched.append(len(vs)) or run_block(vs, *a))
    got = study.summarize_block(runs, min_batch=2)
    assert batched == [3]  # the lone Maxwell run went through the single engine
    for (summary, _), run in zip(got, runs):
        assert_same(summary, single_within(run[0], run[2]))
    # kb_sweep: without --block, a block of fewer than MIN_BATCH runs runs run by run; a --block given is batched
    assert study.block_sizes(None) == (study.BLOCK, study.MIN_BATCH) and study.block_sizes(3) == (3, 1)
