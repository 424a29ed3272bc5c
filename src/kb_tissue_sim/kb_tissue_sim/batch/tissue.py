"""tissue.TissueContact over runs: the motion, the five tissue models, the sensor's noise and
dropout in numpy over N; an inexact tracker (rare in studies) stays each run's own Tracker.

Each run's noise comes from its own Generator, drawn CHUNK periods at a time: the same numbers, in
the same order, as one draw of 3 a period (a Generator's uniform fills an array draw by draw).
"""
from __future__ import annotations

import numpy as np

from kb_common import runs
from kb_common.stamps import NS
from kb_tissue_sim import config
from kb_tissue_sim.batch import BatchContact
from kb_tissue_sim.motion import MotionSample, PhysiologicalMotion, sinusoid_sums

CHUNK = 1000  # periods of noise drawn at once per run (24 kB a run)


class TissueBatch:
    """update(t, tool_p (N,3), tool_v (N,3)) -> BatchContact, as TissueContact.update for each run."""

    def __init__(self, contacts: list):
        self.contacts = list(contacts)  # each run's TissueContact: its generator, tracker, motion
        self._arrays()
        self._noise = np.empty((len(contacts), 0, 3))
        self._rest = None  # (N, 3) m, the tool tips at first contact
        self._last = None  # (t, drive (N,), Fe (N,))

    def _arrays(self):
        c = self.contacts
        self.model = runs.stack([x.tissue for x in c])  # its own drive and step give the N values
        self.amplitude = np.array([x.noise_amplitude for x in c])
        self.dropout = np.array([x.dropout for x in c], float).reshape(len(c), 2)
        self.exact = all(x.tracker.exact for x in c)
        self.synthetic = isinstance(c[0].motion, PhysiologicalMotion)
        if self.synthetic:
            self.motion_terms = tuple(np.stack(x, axis=-1) for x in zip(*(x.motion.terms for x in c)))

    def keep(self, idx):
        idx = np.asarray(idx, int)
        self.contacts = [self.contacts[i] for i in idx]
        self._arrays()
        self._noise = self._noise[idx]
        if self._rest is not None:
            self._rest = self._rest[idx]
            t, drive, f_e = self._last
            self._last = (t, drive[idx], f_e[idx])

    def _motion(self, t: float) -> tuple:
        """PhysiologicalMotion.sample over runs; any other motion (a replay, VariableMotion), run by run."""
        if not self.synthetic:  # a replayed file, or a varying rhythm: each run's own
            m = [c.motion.sample(t) for c in self.contacts]
            return tuple(np.array([getattr(x, f) for x in m]) for f in ("position", "velocity", "acceleration"))
        return tuple(x.T for x in sinusoid_sums(self.motion_terms, t))

    def _draw_noise(self) -> np.ndarray:
        if not self._noise.shape[1]:
            self._noise = np.array([c.rng.uniform(-a, a, (CHUNK, 3)) for c, a in zip(self.contacts, self.amplitude)])
        noise, self._noise = self._noise[:, 0], self._noise[:, 1:]
        return noise

    def update(self, t: float, tool_p: np.ndarray, tool_v: np.ndarray) -> BatchContact:
        if self._rest is None:
            self._rest = np.array(tool_p, float)
        position, velocity, acceleration = self._motion(t)
        x_c = self._rest[:, 2] + position[:, 2] - tool_p[:, 2]  # eq. 1: xc = x + xt
        x_c_dot = velocity[:, 2] - tool_v[:, 2]
        drive = self.model.drive(x_c, x_c_dot)
        if self._last is None:
            f_e = np.zeros(len(x_c))  # first contact
        else:
            t0, drive_0, f_0 = self._last
            f_e = self.model.step(f_0, drive_0, drive, t - t0)
        self._last = (t, drive, f_e)
        force = np.zeros((len(f_e), 3))
        force[:, 2] = f_e
        measured = force + self._draw_noise()
        measured[(self.dropout[:, 0] <= t) & (t < self.dropout[:, 1])] = np.nan
        tissue = (self._rest + position, velocity, acceleration)
        ns = round(t * NS)
        if self.exact:  # the capture time as the single contact's tracker gives it: t to the ns
            return BatchContact(force, measured, *tissue, np.full(len(f_e), ns / NS))
        tracked = [c.tracker.update(ns, MotionSample(*(x[i] for x in tissue))) for i, c in enumerate(self.contacts)]
        return BatchContact(force, measured, *(np.array([getattr(m, f) for m in tracked])
                                               for f in ("position", "velocity", "acceleration")),
                            np.array([c.tracker.sample_ns / NS for c in self.contacts]))


def make_tissue_batch(vs: list) -> TissueBatch:
    """The tissue_sim dicts of N runs, of one structure (model, motion file, tracker exact or not)."""
    return TissueBatch([config.make_tissue(v) for v in vs])
