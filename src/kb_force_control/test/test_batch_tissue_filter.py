"""make_tissue_filter_batch equals N tissue_filter filters (pass-through, continuous observer, sampled)."""
import numpy as np
import pytest
from batch_equal import assert_close

from kb_force_control import config
from kb_force_control.batch.tissue_filter import make_tissue_filter_batch

pytestmark = [pytest.mark.unit, pytest.mark.simd]

N = 8


def settings(bandwidth, mode="continuous"):
    return {"tissue_filter_bandwidth": bandwidth, "tissue_filter_mode": mode, "control_rate": 1000.0}


@pytest.mark.parametrize("bandwidth, mode", [(0.0, "continuous"), (1.0, "continuous"), (0.0, "sampled"),
                                             (1.0, "sampled")])
def test_the_filter_equals_its_singles(bandwidth, mode):
    rng = np.random.default_rng(5)
    vs = [settings(bandwidth * rng.uniform(2, 60), mode) for _ in range(N)]
    batch, singles = make_tissue_filter_batch(vs), [config.make_tissue_filter(v) for v in vs]
    rates = rng.integers(1, 40, N)  # periods between a run's samples: each run has its own tracker
    p = rng.normal(0, 0.01, (N, 3))
    for i in range(300):
        if i == 100:
            keep = np.array([1, 4, 5, 6])
            batch.keep(keep)
            singles, rates, p = [singles[j] for j in keep], rates[keep], p[keep]
        new = i % rates == 0
        p = np.where(new[:, None], rng.normal(0, 0.01, p.shape) + np.sin(i * 0.01), p)  # a held, noisy report
        v, a = rng.normal(0, 0.1, p.shape), rng.normal(0, 1, p.shape)
        got = batch.update(p, v, a, np.zeros(len(p)), i * 1e-3)
        want = [f.update(*x, 0.0, i * 1e-3) for f, x in zip(singles, zip(p, v, a))]
        for k in range(3):
            assert_close(got[k], [w[k] for w in want], f"estimate {k} at period {i}")


def test_a_batch_mixing_pass_through_and_observer_or_two_modes_is_refused():
    with pytest.raises(ValueError, match="bandwidth > 0, not both"):
        make_tissue_filter_batch([settings(b) for b in (0.0, 5.0)])
    with pytest.raises(ValueError, match="one tissue_filter_mode"):
        make_tissue_filter_batch([settings(5.0, mode) for mode in ("continuous", "sampled")])
