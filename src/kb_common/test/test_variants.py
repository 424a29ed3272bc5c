"""kb_common.variants: a block's runs split by variant, each sub-batch on its runs, scattered back."""
import numpy as np
import pytest

from kb_common.variants import Variants

pytestmark = pytest.mark.unit


class Scaled:
    """A toy sub-batch: its runs' values times its variant's factor."""

    def __init__(self, factor, values):
        self.factor, self.values = factor, np.array(values, float)

    def keep(self, idx):
        self.values = self.values[idx]

    def out(self, x, offset):
        return self.factor * self.values + x + offset, self.values > 2


def test_each_variant_computes_its_runs_and_keep_reorders_and_drops_variants():
    keys = ["a", "b", "a", "c", "b"]
    values = np.arange(5.0)
    v = Variants(keys, lambda pos: Scaled({"a": 1.0, "b": 10.0, "c": 100.0}[keys[pos[0]]], values[pos]))
    assert [list(p) for p, _ in v.parts] == [[0, 2], [1, 4], [3]]
    got, big = v.call("out", np.full(5, 0.5), 1.0)
    assert np.array_equal(got, [1.5, 11.5, 3.5, 301.5, 41.5]) and np.array_equal(big, values > 2)
    v.keep(np.array([4, 0, 1]))  # c has no run left
    assert len(v) == 3 and len(v.parts) == 2
    got, _ = v.call("out", np.zeros(3), 0.0)
    assert np.array_equal(got, [40.0, 0.0, 10.0])
    v.keep(np.array([1]))
    got, _ = v.call("out", np.zeros(1), 0.0)
    assert np.array_equal(got, [0.0]) and len(v.parts) == 1
