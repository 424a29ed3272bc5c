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
from kb_common import runs
from kb_experiments import study, sweep
from kb_force_control.laws import LAW_NAMES
from kb_force_control.reference import PROFILES
from kb_force_control.tissue_filter import MODES
from kb_suite import batch_engine, batch_twins
from kb_suite.batch_summary import RunEnd
from kb_suite.scenario import make_plan
from kb_tissue_sim import tissue_models
from kb_tissue_sim.tissue_models.kelvin_boltzmann import KelvinBoltzmann

DURATION = 0.3
DELAYS = (0, 1, 2)  # d2m2_plant.command_delay, periods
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


class Exploding(KelvinBoltzmann):
    """Kelvin-Boltzmann tissue whose force turns NaN above 1.5 N when its alpha is above 0.06 s
    (the marked runs only; on one run or a stack of them)."""

    def step(self, f_e, drive_0, drive_1, dt):
        return runs.select((self.alpha > 0.06) & (f_e > 1.5), math.nan, super().step(f_e, drive_0, drive_1, dt))


NAN = {"tissue_sim": {"model": "kelvin_boltzmann", "alpha": 0.07, "seed": 2}, "force_filter": {"max_coast": 1000}}
CAMERA = {"tracking_rate": 30.0}
# every registry's values, cycled over the block's runs (the counts are coprime but for the delays and
# profiles, whose cycle is shifted): each law, model, tracker, delay and profile at least twice
AXES = (LAW_NAMES, tissue_models.NAMES, ({}, CAMERA), DELAYS, PROFILES)


def mixed_runs() -> list:
    """(name, changes, law) of a block mixing every axis, with every outcome on some of its runs."""
    out = []
    for i in range(2 * len(LAW_NAMES) * len(tissue_models.NAMES) // 5):
        law, model, tracker, delay, profile = (axis[(i + i // 3 * (k == 4)) % len(axis)] for k, axis in enumerate(AXES))
        modes = {"tissue_filter_mode": MODES[i // 2 % 2]} if tracker else {}  # continuous, sampled
        out.append((f"{law}, {model}, {'camera' if tracker else 'exact'}, delay {delay}, {profile}",
                    {"tissue_sim": {"model": model, "seed": i, **tracker}, "d2m2_plant": {"command_delay": delay},
                     "force_reference": {"profile": profile}, "adaptive_force_controller": modes}, law))
    return out


OUTCOMES = {"safe stop": {"adaptive_force_controller": STOP_SOON}, "NaN": NAN, "robot guard": RUNS["robot guard"],
            "fault": RUNS["fault"], "fault at the first period": RUNS["fault at the first period"],
            "error": RUNS["error"]}  # from the last run back (the third's Kelvin-Voigt trips the robot guard anyway)


def merged(a: dict, b: dict) -> dict:
    return {node: {**a.get(node, {}), **b.get(node, {})} for node in {*a, *b}}


@pytest.mark.simd
@pytest.mark.unit
@pytest.mark.parametrize("end_at_safe_stop", [False, True])
def test_each_run_of_a_mixed_block_ends_as_its_single_run(monkeypatch, end_at_safe_stop):
    """One block of every law, tissue model, tracker, command delay and reference profile, the
    tissue filter on (a camera's) and off: each run ends as its single run, the outcomes of
    OUTCOMES put on the last runs (each keeps its law and other axes). A NaN force is no limit's
    trip: the controller's non-finite command latches the safe stop (with NaN figures); the
    "unstable" outcome a finite force above 100 N would give is the robot guard's stop first (its
    limit is at most 100 N), so no parameter reaches it: the rule is tested on a summary below."""
    monkeypatch.setitem(tissue_models.CLASSES, "kelvin_boltzmann", Exploding)
    cases = mixed_runs()
    for k, (outcome, changes) in enumerate(OUTCOMES.items()):
        name, base, law = cases[-1 - k]
        cases[-1 - k] = (outcome, merged(base, changes), law)
    vs = [values(changes, law) for _, changes, law in cases]
    assert len({batch_engine.structure(v) for v in vs}) == 1
    for axis, node, name in ((LAW_NAMES, "adaptive_force_controller", "law"), (DELAYS, "d2m2_plant", "command_delay"),
                             (tissue_models.NAMES, "tissue_sim", "model"), (PROFILES, "force_reference", "profile")):
        assert {v[node][name] for v in vs} == set(axis)
    assert {v["adaptive_force_controller"]["tissue_filter_bandwidth"] > 0 for v in vs} == {False, True}
    expected = [single_within(v, 0.1, end_at_safe_stop) for v in vs]
    ends = {name: s for (name, _, _), (s, _) in zip(cases, expected)}
    assert "ok" in {ends[name].outcome for name in ends if name not in OUTCOMES}  # (a Kelvin-Voigt step or two
    # trips the robot guard at the start)
    assert {name: ends[name].outcome for name in OUTCOMES} == {
        "safe stop": "safe stop", "NaN": "safe stop", "fault": "fault", "fault at the first period": "fault",
        "robot guard": "safe stop", "error": "error"}
    assert math.isnan(ends["NaN"].max_abs_f_e) and not math.isnan(ends["safe stop"].max_abs_f_e)
    assert ends["robot guard"].detail.startswith("ROBOT GUARD STOP")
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
    seeded variability (the tissue's motion run by run) and a metronome's (the block's periodic
    motion), in one block with a run of the continuous observer (the block's tissue filters then
    run by run: the harmonic mode has no twin)."""
    vs = [values({"tissue_sim": {"tracking_rate": 30.0, "tracking_delay": 0.04, "tracking_noise": 1e-4, "seed": seed,
                                 "heart_rate_variability": hrv, "respiration_variability": rv},
                  "adaptive_force_controller": {"tissue_filter_mode": mode}})
          for seed, hrv, rv, mode in ((3, 0.05, 0.1, "harmonic"), (4, 0.0, 0.0, "harmonic"),
                                      (5, 0.08, 0.1, "continuous"))]
    assert len({batch_engine.structure(v) for v in vs}) == 1
    for got, want in zip(batch(vs, 0.1), [single_within(v, 0.1) for v in vs]):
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
        ({"d2m2_plant": {"substeps": 2}}, "adaptive"), ({"tissue_sim": {"seed": 3}}, "fixed"),
        ({"d2m2_plant": {"command_delay": 2}}, "adaptive"), ({"tissue_sim": {"seed": 5}}, "adaptive"))]
    assert batch_engine.structure(paper) == batch_engine.structure(runs[0][0])
    # another model, law or delay is the same structure; other substeps (the integration's loop) are not
    assert batch_engine.blocks(runs, 2) == [[0, 1], [3, 4], [5], [2]]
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
    runs.append((values({"d2m2_plant": {"substeps": 2}}), DURATION, 10.0, False))
    batched, run_block = [], batch_engine.run_block
    monkeypatch.setattr(batch_engine, "run_block", lambda vs, *a: batched.append(len(vs)) or run_block(vs, *a))
    got = study.summarize_block(runs, min_batch=2)
    assert batched == [3]  # the lone run of two substeps went through the single engine
    for (summary, _), run in zip(got, runs):
        assert_same(summary, single_within(run[0], run[2]))
    # kb_sweep: without --block, a block of fewer than MIN_BATCH runs runs run by run; a --block given is batched
    assert study.block_sizes(None) == (study.BLOCK, study.MIN_BATCH) and study.block_sizes(3) == (3, 1)
