"""Equality of a batched twin with N single objects: relative 1e-9."""
import numpy as np

RTOL = 1e-9


def assert_close(batch, singles, what: str = ""):
    """batch (N, ...) equals the stacked single results to RTOL, relative to each quantity's scale
    (a value crossing zero is compared with the size of its signal, not with itself)."""
    batch, singles = np.asarray(batch, float), np.asarray(singles, float)
    assert batch.shape == singles.shape, what
    finite = np.isfinite(singles)
    assert np.array_equal(finite, np.isfinite(batch)), f"{what}: non-finite values differ"
    scale = np.max(np.abs(singles[finite]), initial=0.0)
    np.testing.assert_allclose(batch[finite], singles[finite], rtol=RTOL, atol=RTOL * scale, err_msg=what)
