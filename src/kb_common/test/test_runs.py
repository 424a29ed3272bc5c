"""kb_common.runs: a block's state for any single-run class (stack, take, where), and the kernels'
branches; every registered force law's kernel gives a block the single laws' numbers."""
from typing import NamedTuple

import numpy as np
import pytest

from kb_common import runs
from kb_common.spec import resolve
from kb_force_control import config
from kb_force_control.batch.laws import LawBatch
from kb_force_control.force_law import ForceInputs
from kb_force_control.laws import LAW_NAMES, make_law
from kb_force_control.reference import StepsReference

pytestmark = pytest.mark.unit


class State(NamedTuple):
    x: float
    v: np.ndarray
    mode: str


def test_stack_take_and_where_keep_the_run_axis_last():
    block = runs.stack([State(float(i), np.array([i, 10 * i]), "a") for i in range(4)])
    assert block.x.shape == (4,) and block.v.shape == (2, 4) and block.mode == "a"
    two = runs.take(block, [3, 1])
    assert two.x.tolist() == [3.0, 1.0] and two.v.tolist() == [[3, 1], [30, 10]]
    mixed = runs.where(np.array([True, False]), two._replace(x=two.x * 0, v=two.v * 0), two)
    assert mixed.x.tolist() == [0.0, 1.0] and mixed.v.tolist() == [[0, 1], [0, 10]]


def test_a_block_of_two_str_settings_is_refused_naming_the_field():
    with pytest.raises(ValueError, match="a batch holds runs of one mode"):
        runs.stack([State(0.0, np.zeros(2), "a"), State(0.0, np.zeros(2), "b")])


def test_a_stacked_dataclass_skips_its_checks_and_keeps_its_methods():
    steps = runs.stack([StepsReference((1.0, 2.0), 0.1 * (i + 1), 0.05) for i in range(3)])
    assert steps.levels.shape == (2, 3) and steps.hold.tolist() == pytest.approx([0.1, 0.2, 0.3])


def test_select_and_clip_branch_for_one_run_and_for_runs():
    assert runs.select(True, 1.0, 2.0) == 1.0 and runs.clip(5.0, 0.0, 1.0) == 1.0
    assert np.isnan(runs.clip(float("nan"), 0.0, 1.0))
    assert runs.select(np.array([True, False]), 1.0, 2.0).tolist() == [1.0, 2.0]
    assert runs.clip(np.array([-1.0, np.nan, 3.0]), 0.0, 1.0).tolist()[::2] == [0.0, 1.0]


def _same(law: str):
    """Bit for bit: the kernel does the same operations on each run's floats as on the block's
    arrays. kb_identified's fit multiplies by numpy's @ for one run and einsum for runs, whose sums
    may round differently in the last bit: 1e-9 relative, as the controller batch's equality."""
    if law == "kb_identified":
        return lambda got, want, msg="": np.testing.assert_allclose(got, want, rtol=1e-9, err_msg=msg)
    return lambda got, want, msg="": np.testing.assert_array_equal(got, want, err_msg=msg)


@pytest.mark.parametrize("law", LAW_NAMES)
def test_every_registered_law_runs_as_a_block_with_its_single_laws_numbers(law):
    same = _same(law)
    rng = np.random.default_rng(3)
    vs = [resolve(config.CONTROLLER_PARAMS, {"law": law, "k": rng.uniform(0.1, 1.0), "a": rng.uniform(0.2, 5.0),
                                             "L1": rng.uniform(0, 0.5), "L3": rng.uniform(0, 3),
                                             "id_warmup": 0.05, "id_filter_time": 0.005}) for _ in range(5)]
    block, singles = LawBatch([make_law(v) for v in vs]), [make_law(v) for v in vs]
    for i in range(200):
        m = ForceInputs(*rng.normal([3, 0, 3, 0, 0, 0, 0, 0, 0.02], [1, 5, 0.1, 1, 1, 0.01, 0.01, 0.1, 0.01], (5, 9)).T)
        active = rng.random(5) < 0.9
        if i == 50:
            block.soften(active, np.full(5, 0.5))
            for j in np.flatnonzero(active):
                singles[j].soften(0.5)
        u, theta = block.update(m, 1e-3, active)
        for j, single in enumerate(singles):
            if active[j]:
                out = single.update(ForceInputs(*(x[j] for x in (m.f_e, m.f_e_dot, m.f_d, m.f_d_dot, m.f_d_ddot,
                                                                    m.x_dot, m.x_t_dot, m.x_t_ddot, m.x_c))), 1e-3)
                same(u[j], out.u, f"{law} u of run {j} at {i}")
                same(theta[j], out.theta_hat)
        same(block.theta_hat, np.array([s.theta_hat for s in singles]))
