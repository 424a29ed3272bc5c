"""The controller twin's force law over N runs, chosen by the block's `law`: a vectorised twin
where there is one, else PerRunLaws (the single law objects one by one)."""
from __future__ import annotations

import numpy as np

from kb_force_control.batch.identified import IdentifiedLawBatch
from kb_force_control.batch.kb_adaptive import AdaptiveLawBatch
from kb_force_control.batch.other_laws import AdmittanceBatch, ElasticLawBatch, PIBatch
from kb_force_control.force_law import ForceInputs
from kb_force_control.laws import PAPER_LAWS, make_law


class PerRunLaws:
    """N single laws behind the batch law's interface (update / soften / theta_hat / keep)."""

    def __init__(self, singles: list):
        self.singles = singles

    def keep(self, idx):
        self.singles = [self.singles[i] for i in idx]

    @property
    def theta_hat(self) -> np.ndarray:
        return np.array([law.theta_hat for law in self.singles], float)

    def soften(self, mask: np.ndarray, factor: np.ndarray):
        for i in np.flatnonzero(mask):
            self.singles[i].soften(factor[i])

    def update(self, m: ForceInputs, period: float, active: np.ndarray):
        u, theta = np.full(len(self.singles), np.nan), self.theta_hat
        for i in np.flatnonzero(active):
            out = self.singles[i].update(ForceInputs(*(getattr(m, f)[i] for f in ForceInputs.__dataclass_fields__)),
                                         period)
            u[i], theta[i] = out.u, out.theta_hat
        return u, theta


VECTORISED = {**{law: AdaptiveLawBatch for law in PAPER_LAWS}, "kb_identified": IdentifiedLawBatch,
              "elastic_adaptive": ElasticLawBatch, "pi": PIBatch, "impedance": AdmittanceBatch}


def make_law_batch(vs: list, per_run: bool = False):
    """The laws of N runs' controller dicts, all of one `law`; per_run: PerRunLaws whatever the law."""
    names = {v["law"] for v in vs}
    if len(names) != 1:
        raise ValueError("a controller batch holds runs of one law")
    singles = [make_law(v) for v in vs]
    twin = None if per_run else VECTORISED.get(names.pop())
    return twin(singles) if twin else PerRunLaws(singles)
