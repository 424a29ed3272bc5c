"""The controller batch's force law: N single laws of one `law` as one, their gains and states
stacked (kb_common.runs) and advanced by the law's own kernel (force_law.KernelLaw)."""
from __future__ import annotations

import numpy as np

from kb_common import runs
from kb_force_control.force_law import ForceInputs
from kb_force_control.laws import make_law


class LawBatch:
    """update(m, period, active) -> (u (N,), θ̂ used (N, 3)); soften(mask, factor); theta_hat (N, 3)."""

    def __init__(self, singles: list):
        """singles: the runs' laws, fresh, all of one class (their str settings equal: ValueError if not)."""
        if len({type(law) for law in singles}) != 1:
            raise ValueError("a controller batch holds runs of one law")
        self.step, self.theta_of = singles[0].step, singles[0].theta_of
        self.gains = runs.stack([law.gains for law in singles])
        self.state = runs.stack([law.state for law in singles])

    def keep(self, idx):
        self.gains, self.state = runs.take(self.gains, idx), runs.take(self.state, idx)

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


def make_law_batch(vs: list) -> LawBatch:
    """The laws of N runs' controller dicts, all of one `law`."""
    if len({v["law"] for v in vs}) != 1:
        raise ValueError("a controller batch holds runs of one law")
    return LawBatch([make_law(v) for v in vs])
