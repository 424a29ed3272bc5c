"""Every registered force law (laws.LAW_NAMES) run as a block (batch/laws.LawBatch: the runs'
gains and states stacked, the law's own kernel) gives its single laws' numbers."""
import numpy as np
import pytest

from kb_common.spec import resolve
from kb_force_control import config
from kb_force_control.batch.laws import LawBatch
from kb_force_control.force_law import ForceInputs
from kb_force_control.laws import LAW_NAMES, make_law

pytestmark = pytest.mark.unit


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
