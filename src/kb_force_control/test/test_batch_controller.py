"""make_controller_batch equals N cartesian.CartesianController objects: every law, the safe stop
(force limit, guard, non-finite command) with its retract and hold, saturations, per-run parameters."""
import numpy as np
import pytest
from batch_equal import assert_close

from d2m2_description.model import WORKING_TIP, load_model, tool_kinematics, working_pose
from kb_common.spec import resolve
from kb_force_control import config
from kb_force_control.batch import BatchMeasurement
from kb_force_control.batch.controller import NON_FINITE, ControllerBatch
from kb_force_control.cartesian import Measurement
from kb_force_control.laws import LAW_NAMES

pytestmark = [pytest.mark.unit, pytest.mark.simd]

N = 8
DT = 1e-3
MODEL = load_model()
Q0 = working_pose(MODEL, MODEL.createData(), WORKING_TIP)


def _runs(law, rng, **structure):
    """Per-run numbers spread so that the runs take different paths: some stop on the force limit,
    some on the guard, some saturate u or the wrench."""
    vs = []
    for i in range(N):
        vs.append(resolve(config.CONTROLLER_PARAMS, {
            "law": law, **structure, "k": rng.uniform(0.1, 1.0), "a": rng.uniform(0.2, 5.0),
            "L1": rng.uniform(0, 0.5), "L2": rng.uniform(0, 0.5), "L3": rng.uniform(0, 3),
            "force_limit": [4.0, 8.0][i % 2], "release_force": rng.uniform(0.3, 1.0),
            "u_limit": [50.0, 2.0][i % 3 == 0], "wrench_limit": [60.0, 8.0][i % 4 == 1],
            "guard_threshold": [8.0, 0.5][i % 5 == 2], "guard_steps": int(rng.integers(0, 3)),
            "guard_hold": rng.uniform(0, 0.02), "model_mass_scale": rng.uniform(0.9, 1.1),
            "tracking_kp": rng.uniform(100, 500), "axis_kd": rng.uniform(20, 60),
            # kb_identified: its fit and its scheduled k within these short runs
            "id_warmup": rng.uniform(0.02, 0.15), "id_filter_time": rng.uniform(0.002, 0.01),
            "id_forgetting_time": rng.uniform(0.2, 5.0), "pole_target": rng.uniform(50, 300)}))
    return vs


class Twins:
    def __init__(self, vs):
        self.batch = ControllerBatch(vs)
        self.singles = [config.make_controller(v) for v in vs]

    def step(self, t, m: BatchMeasurement):
        got = self.batch.update(t, m, DT)
        want = [c.update(t, Measurement(m.q[i], m.v[i], m.tissue_p[i], m.tissue_v[i], m.tissue_a[i], m.force[i],
                                        m.force_rate[i], tuple(r[i] for r in m.reference)), DT)
                for i, c in enumerate(self.singles)]
        for name in ("wrench", "u_task", "theta_hat"):
            assert_close(getattr(got, name), [getattr(w, name) for w in want], f"{name} at t = {t}")
        assert np.array_equal(self.batch.stopped, [c.safety.stopped for c in self.singles])
        assert self.batch.stop_reason == [c.safety.reason for c in self.singles]
        assert_close(self.batch.stop_time, [np.nan if c.safety.stop_time is None else c.safety.stop_time
                                            for c in self.singles], "stop_time")
        return got

    def keep(self, idx):
        self.batch.keep(idx)
        self.singles = [self.singles[i] for i in idx]


def _measurement(rng, n, force, q_jitter=1e-3):
    return BatchMeasurement(
        q=Q0 + rng.normal(0, q_jitter, (n, 5)), v=rng.normal(0, 0.05, (n, 5)),
        tissue_p=WORKING_TIP + rng.normal(0, 1e-3, (n, 3)), tissue_v=rng.normal(0, 0.01, (n, 3)),
        tissue_a=rng.normal(0, 0.1, (n, 3)), force=force, force_rate=rng.normal(0, 5, (n, 3)),
        reference=(3 + rng.normal(0, 0.1, n), rng.normal(0, 1, n), rng.normal(0, 1, n)))


@pytest.mark.parametrize("law", LAW_NAMES)
def test_random_inputs_every_law(law):
    rng = np.random.default_rng(11)
    twins = Twins(_runs(law, rng))
    for i in range(120):
        if i == 60:  # runs end (dropped from the block), the others go on
            twins.keep(np.array([0, 1, 2, 4, 5, 6, 7]))
        n = len(twins.singles)
        force = np.column_stack([rng.normal(0, 0.2, (n, 2)), rng.uniform(0, 4.2, n)])  # at times above a limit
        m = _measurement(rng, n, force)
        if i == 10:  # a non-finite force on a run still tracking: its safe stop, this period
            m.force[np.flatnonzero(~twins.batch.stopped)[:1]] = np.nan
        twins.step(i * DT, m)
    # the nan run's stop: the non-finite command's, or the guard's first if its energy (now nan) stops it
    assert any(r == NON_FINITE or "difference nan" in r for r in twins.batch.stop_reason)
    assert any(reason.startswith("contact force") for reason in twins.batch.stop_reason)


def _closed_loop(twins, rng, periods=300):
    """A toy 1-D plant on the contact normal: z̈ = u_task_z, the paper's Kelvin-Boltzmann tissue below
    z = 0 (the working tip's height; eq. 6: α·Ḟe + Fe = γ·d + β·ḋ, d = −z the indentation), Fe and
    Ḟe measured with noise; q, v move the tip by z (J⁺ at the working pose)."""
    n = len(twins.singles)
    data = MODEL.createData()
    lift = np.linalg.pinv(tool_kinematics(MODEL, data, Q0, np.zeros(5)).J[:3])[:, 2]  # dq per m of tip z
    z, z_dot, f_e = np.full(n, 0.001), np.zeros(n), np.zeros(n)
    for i in range(periods):
        f_e_dot = np.where((z < 0) | (f_e > 0), (-100.65 * z - 30.705 * z_dot - f_e) / 0.0567, 0.0)
        force = np.column_stack([np.zeros((n, 2)), f_e + rng.uniform(-0.01, 0.01, n)])
        m = BatchMeasurement(q=Q0 + z[:, None] * lift, v=z_dot[:, None] * lift, tissue_p=np.tile(WORKING_TIP, (n, 1)),
                             tissue_v=np.zeros((n, 3)), tissue_a=np.zeros((n, 3)), force=force,
                             force_rate=np.column_stack([np.zeros((n, 2)), f_e_dot + rng.uniform(-3, 3, n)]),
                             reference=(3 + np.sin(i * DT * np.arange(1, n + 1)), np.zeros(n), np.zeros(n)))
        command = twins.step(i * DT, m)
        f_e = np.maximum(0.0, f_e + DT * f_e_dot)
        z_dot = z_dot + DT * command.u_task[:, 2]
        z = z + DT * z_dot


@pytest.mark.parametrize("law,structure", [("kb_adaptive", {}), ("kb_adaptive", {"regressor": "sliding"}),
                                           ("kb_adaptive", {"projection": "physical"}), ("kb_fixed", {}),
                                           ("kb_true", {}), ("kb_identified", {}), ("elastic_adaptive", {}),
                                           ("impedance", {}), ("pi", {})])
def test_closed_loop_with_a_toy_plant(law, structure):
    rng = np.random.default_rng(12)
    twins = Twins(_runs(law, rng, **structure))
    _closed_loop(twins, rng)
    modes = {c.safety.mode.label for c in twins.singles}
    assert "tracking" in modes and len(modes) > 1  # some runs stopped (retract, and for most laws hold), others go on
