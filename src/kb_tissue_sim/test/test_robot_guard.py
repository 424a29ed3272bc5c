"""The robot's own limits (kb_tissue_sim.robot_guard): whatever is commanded, the true contact force
stays below 8.5 N; a command above the robot's wrench limit is clipped and counted."""
from types import SimpleNamespace

import numpy as np
import pytest

from kb_common.spec import resolve
from kb_tissue_sim import config as world
from kb_tissue_sim.robot_guard import GuardLimits, RobotGuard

pytestmark = pytest.mark.unit

HARD_LIMIT = 8.5  # N: the guard's contact_force_limit (8.2 N) plus its documented margin (docs/SAFETY.md)


def plant_and_tissue(**plant):
    v = resolve(world.PLANT_PARAMS, {"duration": 1.0, **plant})  # the paper scenario's plant and tissue
    return world.make_plant(v), world.make_tissue(resolve(world.TISSUE_PARAMS, {}))


def drive(plant, tissue, command, seconds: float):
    """The plant and tissue alone, every period commanded `command` (no controller at all); the true Fe."""
    forces = []
    for i in range(round(seconds / plant.period)):
        contact = tissue.update(i * plant.period, plant.tool.p, plant.tool.v_lin)
        forces.append(contact.force[2])
        plant.advance(np.asarray(command, float), contact.force)
    return np.array(forces)


@pytest.mark.parametrize("force_z", [-500.0, -40.0, -15.0, 500.0])
def test_a_forged_command_cannot_push_the_tissue_past_the_hard_limit(force_z):
    plant, tissue = plant_and_tissue()
    fe = drive(plant, tissue, (0.0, 0.0, force_z, 0.0, 0.0, 0.0), 1.5)
    assert fe.max() <= HARD_LIMIT
    guard = plant.guard
    assert guard.stopped and "above the robot's limit" in guard.reason
    assert fe[-1] < 0.5 and not guard.retracting  # retracted out of the tissue, then holding
    z = plant.tool.p[2]
    assert abs(plant.tool.v_lin[2]) < 1e-3 and z == pytest.approx(guard._hold[2], abs=1e-3)


def test_a_command_above_the_robots_wrench_limit_is_clipped_and_counted():
    guard = RobotGuard(GuardLimits(max_force=40.0, max_torque=10.0, contact_force_limit=8.2, horizon=0.02, max_speed=0.25,
                                   release_force=0.5, retract_speed=0.05, clearance=0.02))
    still = SimpleNamespace(v_lin=np.zeros(3))
    w = guard.command(np.array([0.0, 30.0, -40.0, 0.0, 0.0, 20.0]), np.zeros(3), 0.0, None, None, None, still)
    assert np.linalg.norm(w[:3]) == pytest.approx(40.0) and np.linalg.norm(w[3:]) == pytest.approx(10.0)
    assert w[2] / w[1] == pytest.approx(-40.0 / 30.0)  # the direction is kept
    assert guard.clipped == 1 and not guard.stopped
    same = np.array([0.0, 0.0, -20.0, 0.1, 0.0, 0.0])
    assert np.array_equal(guard.command(same, np.zeros(3), 0.001, None, None, None, still), same)
    assert guard.clipped == 1


def _guard() -> RobotGuard:
    return RobotGuard(GuardLimits(max_force=40.0, max_torque=10.0, contact_force_limit=8.2, horizon=0.02,
                                  max_speed=0.5, release_force=0.5, retract_speed=0.05, clearance=0.02))


def _judge(guard: RobotGuard, forces) -> list:
    """The guard's stopped flag after each period of true contact force (N, periods of 1 ms)."""
    still = SimpleNamespace(v_lin=np.zeros(3))
    return [guard._check(i * 1e-3, f, still) or guard.stopped for i, f in enumerate(forces)]


def test_a_one_period_force_step_is_not_a_rise_but_a_sustained_rise_trips_two_periods_later():
    """First contact with a damped memoryless tissue (Kelvin-Voigt, F = k·xc + b·ẋc): the force
    steps 1.1 N in one period, then follows xc (its single-period rate predicted 22.9 N in 20 ms)."""
    step = _guard()
    assert not any(_judge(step, [0.0, 1.1, 1.11, 1.12, 1.13]))
    assert not any(_judge(_guard(), [2.0, 2.0, 3.2, 3.2, 3.2]))  # a lone spike of the rate
    rise = _guard()  # 300 N/s for good, from its first period: tripped at its third (2.9 N + 6 N predicted)
    assert _judge(rise, [2.0 + 0.3 * i for i in range(5)]) == [False, False, False, True, True]
    assert "rising at 300.0 N/s" in rise.reason


def test_a_rise_whose_rate_alternates_about_its_trend_trips_as_a_rise():
    """A tool chattering against beating tissue: +200 N/s of trend, ±600 N/s period to period (the
    rate alternates +800, −400 N/s): no two periods in a row rise, but the force does."""
    chatter = _guard()
    tripped = _judge(chatter, [2.0 + 0.2 * i + 0.3 * (-1) ** i for i in range(8)])
    assert tripped == [False] * 6 + [True] * 2  # at the first period with three rises of five, at 3.5 N


def test_the_robots_limits_are_read_only_and_checked():
    specs = {p.name: p for p in world.PLANT_PARAMS}
    for name in ("max_force", "max_torque", "contact_force_limit", "guard_horizon", "max_speed", "guard_release_force",
                 "guard_retract_speed", "guard_clearance"):
        assert specs[name].read_only, name
    assert "guard_release_force must be below contact_force_limit" in \
        world.check_plant(resolve(world.PLANT_PARAMS, {"guard_release_force": 9.0}))
