"""A block's runs split by one component's own structure: one sub-batch per variant.

A batched component whose runs differ in what its arithmetic branches on or what its arrays'
shapes are (a force law, a tissue model, a reference profile) holds one sub-batch per variant,
each over its own runs; a period computes each variant on its runs' slice of the inputs and
scatters the results back into the block's (N, ...) arrays. A block of several components then
pays, per period, the sum over its components of their variant counts, not their product.
"""
from __future__ import annotations

import numpy as np

from kb_common import runs


class Variants:
    """The runs of a block (positions 0..N-1) by variant: parts, [(positions, sub-batch)]."""

    def __init__(self, keys: list, build):
        """keys: each run's variant (hashable); build(positions) -> the sub-batch of those runs."""
        groups = {}
        for i, key in enumerate(keys):
            groups.setdefault(key, []).append(i)
        self.n = len(keys)
        self.parts = [(np.array(p, int), build(p)) for p in groups.values()]

    def __len__(self) -> int:
        return self.n

    def keep(self, idx):
        """Only the runs idx (block positions), in that order: each sub-batch keeps its own
        (sub.keep(its local positions)); a variant left without runs is dropped."""
        idx = np.asarray(idx, int)
        variant, local = np.empty(self.n, int), np.empty(self.n, int)
        for v, (positions, _) in enumerate(self.parts):
            variant[positions], local[positions] = v, np.arange(len(positions))
        parts = []
        for v, (_, sub) in enumerate(self.parts):
            mine = np.flatnonzero(variant[idx] == v)
            if len(mine):
                sub.keep(local[idx[mine]])
                parts.append((mine, sub))
        self.n, self.parts = len(idx), parts

    def call(self, method: str, *args):
        """Each sub-batch's `method` on its runs' rows of args ((N, ...) arrays; any other
        argument, e.g. the time, as it is): the block's results (gather)."""
        return self.gather([getattr(sub, method)(*(a[positions] if isinstance(a, np.ndarray) else a for a in args))
                            for positions, sub in self.parts])

    def gather(self, outputs: list):
        """The block's (N, ...) array from each part's output (in the order of parts; a tuple of
        arrays gives a tuple); with one variant, its output as it is; None for None (a method
        that returns nothing)."""
        if len(self.parts) == 1 or outputs[0] is None:
            return outputs[0]
        if isinstance(outputs[0], tuple):
            return tuple(self.gather([o[k] for o in outputs]) for k in range(len(outputs[0])))
        arrays = [np.asarray(o) for o in outputs]
        out = np.empty((self.n, *arrays[0].shape[1:]), np.result_type(*arrays))
        for (positions, _), x in zip(self.parts, arrays):
            out[positions] = x
        return out


class Stacked:
    """A variant's single objects as one (runs.stack): its attributes and methods the stacked
    object's (its class's own kernels over the runs), keep(idx) by runs.take."""

    def __init__(self, items: list):
        self.stacked = runs.stack(items)

    def keep(self, idx):
        self.stacked = runs.take(self.stacked, idx)

    def __getattr__(self, name):
        return getattr(self.stacked, name)
