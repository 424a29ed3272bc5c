"""make_tissue_filter_batch: tissue_filter.TissueMotionFilter or SampledMotionFilter over N runs
(update(p, v, a), each (N, 3)): the single filters' own update over (N, 3) arrays, with each run's
ω and period (N, 1).

Bandwidth 0 or not and the mode are the block's structure (the report passes through, or the
continuous observer runs, or the sampled filter); ω and the period are per run, and so is, in
the sampled mode, when a new sample arrives.
"""
from __future__ import annotations

import numpy as np

from kb_common import runs
from kb_force_control import config
from kb_force_control.tissue_filter import SampledMotionFilter, TissueMotionFilter


class TissueFilterBatch(runs.Runs, TissueMotionFilter):
    def __init__(self, singles: list):
        self.omega = np.array([f.omega for f in singles], float)[:, None]  # rad/s
        self.period = np.array([f.period for f in singles], float)[:, None]  # s
        self.passthrough = bool(np.all(self.omega == 0.0))
        if not self.passthrough and np.any(self.omega == 0.0):
            raise ValueError("a tissue filter batch holds runs of bandwidth 0 or runs of bandwidth > 0, not both")
        self._state = None  # p̂, v̂, â, each (N, 3)


class SampledFilterBatch(TissueFilterBatch, SampledMotionFilter):
    """The sampled mode: each run predicts every period and corrects when its own sample is new."""

    def __init__(self, singles: list):
        super().__init__(singles)
        self._last_p = None  # each run's newest sample, m (N, 3)
        self._periods = np.zeros((len(singles), 1))  # control periods since it arrived


def make_tissue_filter_batch(vs: list) -> TissueFilterBatch | None:
    """The adaptive_force_controller dicts of N runs (all of one mode: the block's structure); None
    for the harmonic mode, which has no twin (kb_suite runs it run by run)."""
    if vs[0]["tissue_filter_mode"] == "harmonic":
        return None
    singles = [config.make_tissue_filter(v) for v in vs]
    kinds = {type(f) for f in singles}
    if len(kinds) > 1:
        raise ValueError("a tissue filter batch holds runs of one tissue_filter_mode, not both")
    return (SampledFilterBatch if kinds == {SampledMotionFilter} else TissueFilterBatch)(singles)
