"""make_tissue_filter_batch equals N tissue_filter.TissueMotionFilter objects (observer and pass-through)."""
import numpy as np
import pytest
from batch_equal import assert_close

from kb_force_control import config
from kb_force_control.batch.tissue_filter import make_tissue_filter_batch

N = 8


@pytest.mark.parametrize("bandwidth", [0.0, 1.0])
def test_the_observer_equals_its_singles(bandwidth):
    rng = np.random.default_rng(5)
    vs = [{"tissue_filter_bandwidth": bandwidth * rng.uniform(2, 60), "control_rate": 1000.0} for _ in range(N)]
    batch, singles = make_tissue_filter_batch(vs), [config.make_tissue_filter(v) for v in vs]
    for i in range(300):
        if i == 100:
            keep = np.array([1, 4, 5, 6])
            batch.keep(keep)
            singles = [singles[j] for j in keep]
        p = rng.normal(0, 0.01, (len(singles), 3)) + np.sin(i * 0.01)  # a held, noisy tracker report
        v, a = rng.normal(0, 0.1, p.shape), rng.normal(0, 1, p.shape)
        got = batch.update(p, v, a)
        want = [f.update(*x) for f, x in zip(singles, zip(p, v, a))]
        for k in range(3):
            assert_close(got[k], [w[k] for w in want], f"estimate {k} at period {i}")


def test_a_batch_mixing_pass_through_and_observer_is_refused():
    with pytest.raises(ValueError, match="not both"):
        make_tissue_filter_batch([{"tissue_filter_bandwidth": b, "control_rate": 1000.0} for b in (0.0, 5.0)])
