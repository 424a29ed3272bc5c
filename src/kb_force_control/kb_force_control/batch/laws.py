"""The controller batch's force law: the runs' single laws stacked (kb_common.runs) and advanced
by their law's own kernel (force_law.KernelLaw), one stack per law and str setting (regressor,
projection) among the block's runs (kb_common.variants)."""
from __future__ import annotations

import numpy as np

from kb_common import runs
from kb_common.variants import Variants
from kb_force_control.force_law import ForceInputs
from kb_force_control.laws import make_law


class LawBatch(runs.Runs):
    """update(m, period, active) -> (u (N,), θ̂ used (N, 3)); soften(mask, factor); theta_hat (N, 3)."""

    def __init__(self, singles: list):
        """singles: the runs' laws, fresh, all of one kind (class and str settings: ValueError if not)."""
        if len({type(law) for law in singles}) != 1:
            raise ValueError("a law batch holds runs of one law")
        self.step, self.theta_of = singles[0].step, singles[0].theta_of
        self.gains = runs.stack([law.gains for law in singles])
        self.state = runs.stack([law.state for law in singles])

    @property
    def theta_hat(self) -> np.ndarray:
        return self.theta_of(self.state).T

    def soften(self, mask: np.ndarray, factor: np.ndarray):
        self.state = runs.where(mask, self.state._replace(scale=self.state.scale * factor), self.state)

    def update(self, m: ForceInputs, period: float, active: np.ndarray):
        theta = self.theta_hat
        u, _, _, state = self.step(self.gains, self.state, m, period)
        self.state = runs.where(active, state, self.state)
        return u, theta


class LawsBatch(runs.Runs):
    """LawBatch's interface over runs of several laws: one LawBatch per kind, each on its runs."""

    def __init__(self, singles: list):
        self.laws = Variants([(runs.kind(law.gains), runs.kind(law.state)) for law in singles],
                             lambda positions: LawBatch([singles[i] for i in positions]))

    @property
    def theta_hat(self) -> np.ndarray:
        return self.laws.gather([law.theta_hat for _, law in self.laws.parts])

    def soften(self, mask: np.ndarray, factor: np.ndarray):
        self.laws.call("soften", mask, factor)

    def update(self, m: ForceInputs, period: float, active: np.ndarray):
        return self.laws.gather([law.update(runs.take(m, positions), period, active[positions])
                                 for positions, law in self.laws.parts])


def make_law_batch(vs: list) -> LawsBatch:
    """The laws of N runs' controller dicts (any mix of laws)."""
    return LawsBatch([make_law(v) for v in vs])
