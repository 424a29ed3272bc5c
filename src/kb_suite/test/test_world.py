"""The world in the suite's loop: the tissue tracker, the controller's own tissue filter, the actuation
delay, how kb_run ties the tracker to the filter; the plant's RK4 step and the robot's guard in the
paper's run."""
import math

import numpy as np
import pytest

from d2m2_description import model as dm
from kb_suite import engine
from kb_suite.scenario import make_plan
from kb_common.spec import ConfigError
from kb_force_control.config import TISSUE_FILTER_HZ
from kb_force_control.tissue_filter import TissueMotionFilter
from kb_tissue_sim.motion import MotionSample
from kb_tissue_sim.plant import Plant
from kb_tissue_sim.tracker import Tracker

pytestmark = pytest.mark.unit

MS = 1_000_000  # ns


def truth(ns: int) -> MotionSample:
    t = ns * 1e-9
    return MotionSample(np.array([t, 2 * t, 3 * t]), np.array([1.0, 2.0, 3.0]), np.array([0.5, 0.5, 0.5]))


def test_the_default_tracker_is_exact_and_reports_the_truth():
    tracker = Tracker(0.0, 0.0, 0.0, seed=1)
    sample = truth(7 * MS)
    assert tracker.exact and tracker.update(7 * MS, sample) is sample


def test_a_slow_late_tracker_holds_each_sample_and_delivers_it_delay_later():
    tracker = Tracker(100.0, 0.0, 0.025, seed=1)  # a sample every 10 ms, 25 ms late
    reports = [tracker.update(i * MS, truth(i * MS)) for i in range(60)]
    z = np.array([r.position[2] for r in reports])
    assert np.all(z[:25] == 0.0)  # before the first delivery: the position at first contact
    assert z[25] == 0.0 and z[35] == pytest.approx(3 * 0.010) and z[44] == z[35]  # held between deliveries
    assert z[55] == pytest.approx(3 * 0.030)
    assert all(np.array_equal(r.velocity, np.zeros(3)) and np.array_equal(r.acceleration, np.zeros(3))
               for r in reports)


def test_tracker_noise_is_seeded_white_and_of_its_own_stream():
    def noise(seed):
        tracker = Tracker(0.0, 1e-3, 0.0, seed)
        return np.array([tracker.update(i * MS, truth(0)).position for i in range(4000)])
    a, b, c = noise(1), noise(1), noise(2)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert a.std() == pytest.approx(1e-3, rel=0.05) and abs(np.corrcoef(a[1:, 0], a[:-1, 0])[0, 1]) < 0.05
    exact = make_plan("paper", "adaptive", duration=0.05)
    noisy = make_plan("paper", "adaptive", duration=0.05, changes={"tissue_sim": {"tracking_noise": 1e-4}})
    runs = [engine.run(plan.values, 0.05) for plan in (exact, noisy)]
    assert not np.array_equal(runs[0].f_e, runs[1].f_e)  # the tracker's noise reached the loop
    sensor_noise = [r.f_raw - r.f_e for r in runs]  # the same draws: only their rounding differs
    assert np.max(np.abs(sensor_noise[0] - sensor_noise[1])) < 1e-15


def test_the_tissue_filter_recovers_velocity_and_acceleration_of_a_heartbeat():
    w, dt = 2 * math.pi * 1.2, 1e-3
    f = TissueMotionFilter(10.0, dt)
    for i in range(5000):
        t = i * dt
        p, v, a = f.update(np.full(3, 0.002 * math.sin(w * t)), np.zeros(3), np.zeros(3), t, t)
    assert v[2] == pytest.approx(0.002 * w * math.cos(w * t), abs=0.05 * 0.002 * w)
    # â lags: a triple pole at ω gives 3·atan(1.2/10) = 0.36 rad at 1.2 Hz, an error up to ~36 %
    assert a[2] == pytest.approx(-0.002 * w * w * math.sin(w * t), abs=0.4 * 0.002 * w * w)
    passthrough = TissueMotionFilter(0.0, dt).update(np.ones(3), np.full(3, 2.0), np.full(3, 3.0), 0.0, 0.0)
    assert [x[0] for x in passthrough] == [1.0, 2.0, 3.0]


def test_kb_run_gives_the_controller_its_filter_only_behind_an_inexact_tracker():
    def bandwidth(**tissue):
        plan = make_plan("paper", "adaptive", changes={"tissue_sim": tissue})
        return plan.values["adaptive_force_controller"]["tissue_filter_bandwidth"]
    assert bandwidth() == 0.0
    assert bandwidth(tracking_rate=30.0) == bandwidth(tracking_delay=0.01) == TISSUE_FILTER_HZ
    plan = make_plan("paper", "adaptive", changes={"tissue_sim": {"tracking_rate": 30.0},
                                                   "adaptive_force_controller": {"tissue_filter_bandwidth": 5.0}})
    assert plan.values["adaptive_force_controller"]["tissue_filter_bandwidth"] == 5.0
    with pytest.raises(ConfigError, match=r"tissue_filter_bandwidth must be at most .* = 79.58 Hz"):
        make_plan("paper", "adaptive", changes={"adaptive_force_controller": {"tissue_filter_bandwidth": 100.0}})


def test_the_plant_applies_the_command_of_period_t_minus_delay_zero_before():
    delayed, direct = Plant(dm.WORKING_TIP, 1e-3, 1, command_delay=2), Plant(dm.WORKING_TIP, 1e-3, 1)
    commands = [np.array([0.0, 0.0, -2.0 - i, 0.0, 0.0, 0.0]) for i in range(6)]
    for i, command in enumerate(commands):
        delayed.advance(command, np.zeros(3))
        direct.advance(commands[i - 2] if i >= 2 else np.zeros(6), np.zeros(3))
        np.testing.assert_array_equal(delayed.state.q, direct.state.q)
        np.testing.assert_array_equal(delayed.state.v, direct.state.v)


@pytest.mark.parametrize("tissue, plant", [({"tracking_rate": 30.0, "tracking_noise": 1e-4, "tracking_delay": 0.02}, {}),
                                           ({}, {"command_delay": 2})])
def test_the_tracker_and_the_delay_change_the_run_and_keep_it_finite(tissue, plant):
    base = engine.run(make_plan("paper", "adaptive", duration=1.0).values, 1.0)
    changed = engine.run(make_plan("paper", "adaptive", duration=1.0,
                                   changes={"tissue_sim": tissue, "d2m2_plant": plant}).values, 1.0)
    assert np.isfinite(changed.f_e).all() and np.isfinite(changed.u).all() and not changed.fault
    # (2 periods of delay drive the paper's loop past the force limit: the safe stop, a safe state)
    assert np.max(np.abs(changed.f_e - base.f_e)) > 1e-3


def test_one_rk4_step_per_period_gives_the_contact_force_of_ten():
    forces = {}
    for substeps in (1, 10):
        plan = make_plan("paper", "adaptive", duration=1.0)
        plan.values["d2m2_plant"]["substeps"] = substeps
        forces[substeps] = engine.run(plan.values, 1.0).f_e
    assert make_plan("paper", "adaptive").values["d2m2_plant"]["substeps"] == 1  # the scenario's default
    assert np.max(np.abs(forces[10])) > 0.5  # in contact, pressing
    assert np.max(np.abs(forces[1] - forces[10])) < 1e-9


def test_the_guard_never_acts_in_the_paper_scenario():
    plan = make_plan("paper", "adaptive", duration=12.0)
    loop = engine.Loop(plan.values)
    trace = engine.run(plan.values, 12.0, loop=loop)
    assert not loop.plant.guard.stopped and loop.plant.guard.clipped == 0
    assert trace.safe_stop_at is None


def test_a_scenario_whose_guard_releases_above_its_limit_is_refused():
    with pytest.raises(ConfigError, match="guard_release_force must be below contact_force_limit"):
        make_plan("paper", "adaptive", changes={"d2m2_plant": {"guard_release_force": 9.0}})
