"""make_reference_batch: reference.py's profiles over N runs, sample(t) -> (Fd, Ḟd, F̈d) each (N,).

Each run's profile is built by config.make_reference (random: its seeded draw of the sinusoids),
then its numbers are stacked: multisine and random as sums of sinusoids (eq. 26), zero-padded to
the most terms of any run (a zero term adds exactly 0), steps as levels padded the same way.
"""
from __future__ import annotations

import numpy as np

from kb_force_control import config
from kb_force_control.reference import StepsReference


def _padded(rows: list) -> np.ndarray:
    out = np.zeros((len(rows), max(len(r) for r in rows)))
    for i, r in enumerate(rows):
        out[i, :len(r)] = r
    return out


class MultisineBatch:
    """Fd = offset + Σ A_i·sin(ω_i·t + φ_i) per run (ForceReference; random_reference's too)."""

    def __init__(self, singles: list):
        self.offset = np.array([r.offset for r in singles], float)
        self.a, self.w, self.phase = (_padded([getattr(r, name) for r in singles])
                                      for name in ("amplitudes", "frequencies", "phases"))

    def keep(self, idx):
        self.offset, self.a, self.w, self.phase = self.offset[idx], self.a[idx], self.w[idx], self.phase[idx]

    def sample(self, t: float):
        a, w = self.a, self.w
        arg = w * t + self.phase
        s = np.sin(arg)
        return self.offset + (a * s).sum(axis=1), (a * w * np.cos(arg)).sum(axis=1), (-(a * w * w) * s).sum(axis=1)


class StepsBatch:
    """StepsReference per run: levels held `hold` s, quintic edges of `edge` s, cycling."""

    def __init__(self, singles: list):
        self.levels = _padded([r.levels for r in singles])
        self.count = np.array([len(r.levels) for r in singles])
        self.hold = np.array([r.hold for r in singles], float)
        self.edge = np.array([r.edge for r in singles], float)

    def keep(self, idx):
        self.levels, self.count, self.hold, self.edge = self.levels[idx], self.count[idx], self.hold[idx], self.edge[idx]

    def sample(self, t: float):
        k, within = np.divmod(max(t, 0.0), self.hold + self.edge)  # Python's divmod, as the single
        k = k.astype(int)
        rows = np.arange(len(k))
        a, b = self.levels[rows, k % self.count], self.levels[rows, (k + 1) % self.count]
        edge = self.edge
        tau = (within - self.hold) / edge
        s = tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)
        s_dot = 30 * tau ** 2 * (1 - tau) ** 2 / edge
        s_ddot = 60 * tau * (1 - tau) * (1 - 2 * tau) / edge ** 2
        d = b - a
        held = within < self.hold
        return np.where(held, a, a + d * s), np.where(held, 0.0, d * s_dot), np.where(held, 0.0, d * s_ddot)


def make_reference_batch(vs: list):
    """The force_reference dicts of N runs, all of one profile."""
    singles = [config.make_reference(v) for v in vs]
    steps = {isinstance(r, StepsReference) for r in singles}
    if len(steps) != 1:
        raise ValueError("a reference batch holds runs of one profile")
    return StepsBatch(singles) if steps.pop() else MultisineBatch(singles)
