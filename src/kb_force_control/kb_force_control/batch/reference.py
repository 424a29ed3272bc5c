"""make_reference_batch: reference.py's profiles over N runs, sample(t) -> (Fd, Ḟd, F̈d) each (N,).

Each run's profile is built by config.make_reference (random: its seeded draw of the sinusoids).
Multisine and random are the runs' reference.Sinusoids stacked (kb_common.runs) and summed by
reference.sinusoids; steps are the runs' StepsReference stacked, sampled by reference.steps.
Runs of fewer terms or levels are padded: a zero sinusoid adds exactly 0; each run cycles
through its own count of levels.
"""
from __future__ import annotations

import numpy as np

from kb_common import runs
from kb_force_control import config
from kb_force_control.reference import StepsReference, sinusoids, steps


def _padded(x: np.ndarray, size: int) -> np.ndarray:
    return np.concatenate((x, np.zeros(size - len(x))))


class MultisineBatch(runs.Runs):
    def __init__(self, singles: list):
        size = max(len(r.terms.a) for r in singles)
        self.terms = runs.stack([r.terms._replace(**{f: _padded(getattr(r.terms, f), size) for f in r.terms._fields[1:]})
                                 for r in singles])

    def sample(self, t: float):
        return sinusoids(self.terms, t, runs.dot)


class StepsBatch(runs.Runs):
    """StepsReference per run: levels held `hold` s, quintic edges of `edge` s, cycling."""

    def __init__(self, singles: list):
        size = max(len(r.levels) for r in singles)
        self.steps = runs.stack([StepsReference(tuple(_padded(np.array(r.levels, float), size)), r.hold, r.edge)
                                 for r in singles])  # levels (K, N), hold and edge (N,)
        self.count = np.array([len(r.levels) for r in singles])

    def sample(self, t: float):
        return steps(self.steps, self.count, t)


def make_reference_batch(vs: list):
    """The force_reference dicts of N runs, all of one profile."""
    singles = [config.make_reference(v) for v in vs]
    steps = {isinstance(r, StepsReference) for r in singles}
    if len(steps) != 1:
        raise ValueError("a reference batch holds runs of one profile")
    return StepsBatch(singles) if steps.pop() else MultisineBatch(singles)
