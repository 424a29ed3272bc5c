"""Every registered force law (laws.LAW_NAMES) run as a block (batch/laws.LawBatch: the runs'
gains and states stacked, the law's own kernel), alone or all in one block (a stack per law),
gives its single laws' numbers."""
import numpy as np
import pytest

from kb_common.spec import resolve
from kb_force_control import config
from kb_force_control.batch.laws import make_law_batch
from kb_force_control.force_law import ForceInputs
from kb_force_control.laws import LAW_NAMES, make_law

pytestmark = pytest.mark.unit


def _same(laws: tuple):
    """Bit for bit: the kernel does the same operations on each run's floats as on the block's
    arrays. kb_identified's fit multiplies by numpy's @ for one run and einsum for runs, whose sums
    may round differently in the last bit: 1e-9 relative, as the controller batch's equality."""
    if "kb_identified" in laws:
        return lambda got, want, msg="": np.testing.assert_allclose(got, want, rtol=1e-9, err_msg=msg)
    return lambda got, want, msg="": np.testing.assert_array_equal(got, want, err_msg=msg)


@pytest.mark.parametrize("laws", [(law,) * 5 for law in LAW_NAMES] + [LAW_NAMES * 2],
                         ids=[*LAW_NAMES, "every law in one block"])
def test_every_registered_law_runs_as_a_block_with_its_single_laws_numbers(laws):
    same = _same(laws)
    rng = np.random.default_rng(3)
    vs = [resolve(config.CONTROLLER_PARAMS, {"law": law, "k": rng.uniform(0.1, 1.0), "a": rng.uniform(0.2, 5.0),
                                             "L1": rng.uniform(0, 0.5), "L3": rng.uniform(0, 3),
                                             "id_warmup": 0.05, "id_filter_time": 0.005}) for law in laws]
    block, singles = make_law_batch(vs), [make_law(v) for v in vs]
    for i in range(200):
        if i == 120:  # a run ended: the others kept, reordered
            kept = rng.permutation(len(singles))[:-1]
            block.keep(kept)
            singles, laws = [singles[j] for j in kept], [laws[j] for j in kept]
        n = len(singles)
        m = ForceInputs(*rng.normal([3, 0, 3, 0, 0, 0, 0, 0, 0.02], [1, 5, 0.1, 1, 1, 0.01, 0.01, 0.1, 0.01], (n, 9)).T)
        active = rng.random(n) < 0.9
        if i == 50:
            block.soften(active, np.full(n, 0.5))
            for j in np.flatnonzero(active):
                singles[j].soften(0.5)
        u, theta = block.update(m, 1e-3, active)
        for j, single in enumerate(singles):
            if active[j]:
                out = single.update(ForceInputs(*(x[j] for x in (m.f_e, m.f_e_dot, m.f_d, m.f_d_dot, m.f_d_ddot,
                                                                    m.x_dot, m.x_t_dot, m.x_t_ddot, m.x_c))), 1e-3)
                same(u[j], out.u, f"{laws[j]} u of run {j} at {i}")
                same(theta[j], out.theta_hat)
        same(block.theta_hat, np.array([s.theta_hat for s in singles]))
