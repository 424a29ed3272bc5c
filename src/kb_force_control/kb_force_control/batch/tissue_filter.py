"""make_tissue_filter_batch: tissue_filter.TissueMotionFilter over N runs (update(p, v, a), each (N, 3)).

Bandwidth 0 or not is the block's structure (the report passes through, or the observer runs);
ω and the period are per run.
"""
from __future__ import annotations

import numpy as np

from kb_force_control import config
from kb_force_control.tissue_filter import observer_step


class TissueFilterBatch:
    def __init__(self, singles: list):
        self.omega = np.array([f.omega for f in singles], float)[:, None]  # rad/s
        self.period = np.array([f.period for f in singles], float)[:, None]  # s
        self.passthrough = bool(np.all(self.omega == 0.0))
        if not self.passthrough and np.any(self.omega == 0.0):
            raise ValueError("a tissue filter batch holds runs of bandwidth 0 or runs of bandwidth > 0, not both")
        self._state = None  # p̂, v̂, â, each (N, 3)

    def keep(self, idx):
        self.omega, self.period = self.omega[idx], self.period[idx]
        if self._state is not None:
            self._state = tuple(x[idx] for x in self._state)

    def update(self, p: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple:
        if self.passthrough:
            return p, v, a
        if self._state is None:
            self._state = (np.array(p, float), np.zeros(p.shape), np.zeros(p.shape))
            return self._state
        self._state = observer_step(self._state, p, self.omega, self.period)
        return self._state


def make_tissue_filter_batch(vs: list) -> TissueFilterBatch:
    """The adaptive_force_controller dicts of N runs."""
    return TissueFilterBatch([config.make_tissue_filter(v) for v in vs])
