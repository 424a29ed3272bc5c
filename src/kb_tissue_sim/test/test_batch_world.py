"""The world's batched twins (kb_tissue_sim.batch, d2m2_description.batch) against N single
objects fed the same inputs: kinematics, dynamics, the plant with its guard and delay, the tissue."""
import numpy as np
import pytest
from batch_equal import assert_close

from d2m2_description.batch import Chain, Dynamics
from d2m2_description.model import dynamics_terms, forward_dynamics, load_model, tool_kinematics, working_pose
from kb_common.spec import resolve
from kb_tissue_sim import config as world
from kb_tissue_sim.batch.plant import make_plant_batch
from kb_tissue_sim.batch.tissue import make_tissue_batch
from kb_tissue_sim.tissue_models import NAMES

pytestmark = [pytest.mark.unit, pytest.mark.simd]

# The plant's twin (numpy over runs) against Pinocchio, 200 periods: 6.0e-15 apart here, 2.9e-14 with
# another CPU's numpy emulated (KB_SIMD_SHIFT_ULPS=2); 300 times that, for the BLAS kernels the
# emulation leaves as they are.
REL = 1e-11
# The tissue's twin calls the single contact's functions (lag_step, the motion's numpy) on the same
# operands: bit for bit, on any CPU.
BIT = 0.0


def close(a, b, rel=REL):
    """a equals b to rel, relative to the largest |b| (NaN where NaN)."""
    assert_close(a, b, rtol=rel)


# One evaluation each, numpy against Pinocchio: kinematics and M, h round through some tens of
# operations (at most 1.2e-15 of their scale apart, measured): 1e-14. The forward dynamics solves
# M q̈ = τ − h, which multiplies that by up to cond(M) (276 at these poses; 1.9e-14 apart): 1e-13.
def test_batched_kinematics_and_dynamics_are_pinocchios():
    model = load_model()
    data = model.createData()
    rng = np.random.default_rng(1)
    q = working_pose(model, data, np.array([0.4, 0.0, 0.15])) + 0.3 * rng.standard_normal((20, 5))
    v, tau = rng.standard_normal((20, 5)), rng.standard_normal((20, 5))
    scale = rng.uniform(0.5, 2.0, 20)  # the controller's model_mass_scale
    dynamics = Dynamics(model)
    tools, qddot, (M, h) = Chain(model).tool_kinematics(q, v), dynamics.forward(q, v, tau), dynamics.terms(q, v, scale)
    for i in range(20):
        one = tool_kinematics(model, data, q[i], v[i])
        for name in ("p", "R", "v_lin", "omega", "J", "Jdot_qdot"):
            close(getattr(tools, name)[i], getattr(one, name), 1e-14)
        close(qddot[i], forward_dynamics(model, data, q[i], v[i], tau[i]), 1e-13)
        scaled = load_model(mass_scale=scale[i])
        for got, want in zip((M[i], h[i]), dynamics_terms(scaled, scaled.createData(), q[i], v[i])):
            close(got, want, 1e-14)


def plant_values(**changes):
    v = resolve(world.PLANT_PARAMS, {"duration": 1.0})  # the paper scenario's plant
    return {**v, **changes}


def test_the_plant_batch_moves_as_its_single_plants_guard_stops_delays_and_keep_included():
    """Random wrenches, large enough to be clipped and to trip the guard (its retract and hold on the
    robot's model, each run in its own period), each run its own command delay; keep() mid-way."""
    vs = [plant_values(command_delay=delay, contact_force_limit=lim, initial_tip_position=[0.4, y, 0.15])
          for lim, y, delay in ((8.2, 0.0, 0), (2.0, 0.01, 2), (8.2, -0.01, 1), (5.0, 0.02, 2))]
    singles = [world.make_plant(v) for v in vs]
    batch = make_plant_batch(vs)
    rng = np.random.default_rng(2)
    for k in range(200):
        if k == 120:
            batch.keep(np.array([3, 1, 0]))
            singles = [singles[i] for i in (3, 1, 0)]
        n = len(singles)
        wrench = rng.normal(0.0, 8.0, (n, 6))
        f = np.zeros((n, 3))
        f[:, 2] = 3.0 + 2.0 * np.sin(0.05 * k)
        for p, w, fc in zip(singles, wrench, f):
            p.advance(w, fc)
        batch.advance(wrench, f)
        close(batch.q, [p.state.q for p in singles])
        close(batch.v, [p.state.v for p in singles])
        close(batch.tool_p, [p.tool.p for p in singles])
        close(batch.tool_v, [p.tool.v_lin for p in singles])
        assert batch.guard_stops() == [p.guard.summary() if p.guard.stopped else "" for p in singles]
    assert all(batch.guard_stops())  # flung past max_speed early: the guard's retract and hold compared too


def tissue_values(model, **changes):
    v = resolve(world.TISSUE_PARAMS, {})  # the paper scenario's tissue
    return {**v, "model": model, **changes}


TRACKERS = ({}, {"tracking_rate": 100.0, "tracking_noise": 1e-4, "tracking_delay": 0.005})  # exact, a camera
SENSORS = ((1, 0.01, [0.0, 0.0], 1.2), (2, 0.0, [0.05, 0.08], 1.0), (3, 0.1, [0.0, 0.0], 1.4))  # seed, noise, dropout, Hz


def test_the_tissue_batch_senses_as_its_single_contacts():
    """One block of every model behind both trackers, each run its seed, noise, dropout and motion
    (one a varying rhythm); tool paths in and out of contact; keep() mid-way, reordering."""
    vs = [tissue_values(model, seed=s, noise_amplitude=a, sensor_dropout=d, heart_frequency=hz, **tracker)
          for k, (model, tracker) in enumerate((m, t) for m in NAMES for t in TRACKERS)
          for s, a, d, hz in (SENSORS[k % len(SENSORS)],)]
    vs[3]["heart_rate_variability"] = 0.05
    singles = [world.make_tissue(v) for v in vs]
    batch = make_tissue_batch(vs)
    rng = np.random.default_rng(3)
    p = np.array([[0.4, 0.0, 0.15]] * len(vs)) + 0.01 * rng.standard_normal((len(vs), 3))
    kept = rng.permutation(len(vs))[:len(vs) // 2 + 1]
    for k in range(1500):  # past one CHUNK of noise
        if k == 700:
            batch.keep(kept)
            singles, p = [singles[i] for i in kept], p[kept]
        t = k * 1e-3
        tool_v = np.zeros_like(p)
        tool_v[:, 2] = -0.01 * np.cos(0.01 * k)  # pressing in, then leaving the tissue
        p = p + 1e-3 * tool_v
        got = batch.update(t, p, tool_v)
        want = [c.update(t, pi, vi) for c, pi, vi in zip(singles, p, tool_v)]
        close(got.force, [w.force for w in want], BIT)
        close(got.measured, [w.measured for w in want], BIT)
        close(got.tracked_p, [w.tracked.position for w in want], BIT)
        close(got.tracked_v, [w.tracked.velocity for w in want], BIT)
        close(got.tracked_a, [w.tracked.acceleration for w in want], BIT)
        close(got.tracked_at, [w.tracked_at for w in want], BIT)


def test_a_replayed_motion_is_the_blocks_one_file(tmp_path):
    csv = tmp_path / "motion.csv"
    t = np.linspace(0.0, 2.0, 50)
    csv.write_text("".join(f"{x},{0.001 * np.sin(3 * x)},0.0,{0.002 * np.sin(2 * x)}\n" for x in t))
    vs = [tissue_values("kelvin_boltzmann", motion_csv=str(csv), seed=s) for s in (1, 2)]
    singles = [world.make_tissue(v) for v in vs]
    batch = make_tissue_batch(vs)
    p, zero = np.array([[0.4, 0.0, 0.15]] * 2), np.zeros((2, 3))
    for k in range(300):
        got = batch.update(k * 1e-3, p, zero)
        close(got.force, [c.update(k * 1e-3, pi, vi).force for c, pi, vi in zip(singles, p, zero)], BIT)
