"""The oscillation guard in the suite's loop: the printed gains' oscillation stepped down before the
force limit, the paper's run left alone, each step on /diagnostics and in the bag."""
import numpy as np
import pytest

from node_procs import CONFIG
from kb_suite import engine
from kb_suite.scenario import make_plan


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
