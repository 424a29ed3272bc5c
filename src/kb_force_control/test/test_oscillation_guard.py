"""The oscillation guard: gain steps on a growing oscillation, then the safe stop; silent otherwise."""
import math

import numpy as np
import pytest

from node_procs import CONFIG
from kb_suite import engine
from kb_suite.scenario import make_plan
from kb_force_control.oscillation_guard import GuardSettings, OscillationGuard

SETTINGS = GuardSettings(enabled=True, window=0.01, threshold=8.0, factor=0.5, steps=2, hold=0.05)
T = 1e-3


def feed(guard, signal):
    return [(i * T, guard.observe(i * T, u, T)) for i, u in enumerate(signal)]


@pytest.mark.unit
def test_a_growing_nyquist_oscillation_steps_the_gain_then_stops():
    n = np.arange(400)
    actions = [(t, a) for t, a in feed(OscillationGuard(SETTINGS), 0.5 * np.exp(n / 50.0) * (-1.0) ** n) if a]
    actions = actions[:[a for _, a in actions].index("stop") + 1]  # the controller latches the stop there
    assert [a for _, a in actions] == ["soften", "soften", "stop"]
    first, second, stop = (t for t, _ in actions)
    assert first < 0.1 and second - first >= 0.05 and stop - second >= 0.05  # within tens of ms, then held


@pytest.mark.unit
def test_a_smooth_command_with_noise_never_acts():
    rng = np.random.default_rng(1)
    t = np.arange(5000) * T
    u = 10.0 * np.sin(2.0 * t) + rng.uniform(-1.0, 1.0, t.size)  # 2 rad/s, ±1 m/s² of noise
    guard = OscillationGuard(SETTINGS)
    assert not any(a for _, a in feed(guard, u)) and guard.summary() == "no gain step"


@pytest.mark.unit
def test_disabled_it_watches_but_never_acts():
    guard = OscillationGuard(GuardSettings(False, 0.01, 8.0, 0.5, 2, 0.05))
    n = np.arange(300)
    assert not any(a for _, a in feed(guard, 100.0 * (-1.0) ** n)) and guard.rms > 8.0


@pytest.mark.unit
@pytest.mark.parametrize("kw", [dict(window=0.0), dict(threshold=math.nan), dict(factor=1.0), dict(steps=-1)])
def test_bad_settings_are_refused(kw):
    with pytest.raises(ValueError, match="guard"):
        GuardSettings(**{**SETTINGS.__dict__, **kw})


# The robot's own limits and guard (kb_tissue_sim.robot_guard: the command clip, the force and speed
# trips) act on the printed run before the controller's oscillation guard has stepped k far: out of
# the way here, so that the controller's guard is what these tests see.
ROBOT_GUARD_OFF = {"contact_force_limit": 100.0, "max_speed": 10.0, "max_force": 10000.0, "max_torque": 10000.0}


def printed_run(duration, **controller):
    plan = make_plan("paper_printed", "adaptive", duration=duration,
                     changes={"adaptive_force_controller": controller, "d2m2_plant": ROBOT_GUARD_OFF})
    loop = engine.Loop(plan.values)
    return engine.run(plan.values, duration, loop=loop), loop.controller


@pytest.mark.unit
def test_the_printed_gains_end_below_the_force_limit_with_the_guard_and_at_it_without():
    trace, ctrl = printed_run(1.5)
    assert ctrl.guard.steps_taken >= 3  # k = 3 -> at most 0.375
    assert "gain step(s)" in ctrl.status()[2]["oscillation guard"]
    assert np.all(np.isfinite(trace.f_e)) and trace.f_e.max() < 4.0  # well below the 8 N limit
    assert trace.safe_stop_at is None or "force oscillation" in trace.safe_stop_reason
    trace, ctrl = printed_run(1.5, guard_enabled=False)
    assert "above the limit 8 N" in trace.safe_stop_reason  # what the guard prevents


@pytest.mark.unit
def test_the_paper_scenario_never_trips_the_guard():
    plan = make_plan("paper", "adaptive", duration=1.5, changes={"tissue_sim": {"noise_amplitude": 0.03}})
    loop = engine.Loop(plan.values)
    engine.run(plan.values, 1.5, loop=loop)
    assert loop.controller.guard.steps_taken == 0 and loop.controller.guard.rms < 8.0 / 2


@pytest.mark.process
@pytest.mark.parametrize("engine", ["nodes", "inprocess"])
def test_each_gain_step_is_on_diagnostics_and_in_the_bag(procs, tmp_path, engine):
    from bag_io import read_topics
    bag, scenario = tmp_path / "printed", tmp_path / "printed.yaml"
    scenario.write_text((CONFIG / "paper_printed.yaml").read_text().replace(
        "    duration: 45.0\n", "    duration: 45.0\n" + "".join(f"    {k}: {v}\n" for k, v in ROBOT_GUARD_OFF.items())))
    result = procs.run("kb_run", "--scenario", scenario, "--duration", "0.4", "--engine", engine,
                       "--bag", bag, "--quiet")
    assert result.returncode == 0, result.stderr  # no safe stop: the guard caught the oscillation
    guard = [kv.value for _, m in read_topics(bag, {"/diagnostics"})["/diagnostics"] for s in m.status
             if s.name == "adaptive_force_controller" for kv in s.values if kv.key == "oscillation guard"]
    steps = sorted({int(v.split()[0]) for v in guard if v[0].isdigit()})
    assert steps == [1, 2, 3, 4], guard  # one status per step, each as it happened
    assert any("gain × 0.0625" in v for v in guard)
