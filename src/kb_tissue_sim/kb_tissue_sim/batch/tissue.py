"""tissue.TissueContact over runs: the motion, the tissue models, the sensor's noise and dropout in
numpy over N. The runs' models are one stack per model (kb_common.variants: each computes its
runs' force); a run's motion is the block's sum of sinusoids if it is periodic, else its own
(a replayed file, a varying rhythm); a run's inexact tracker (a camera) is its own Tracker.

Each run's noise comes from its own Generator, drawn CHUNK periods at a time: the same numbers, in
the same order, as one draw of 3 a period (a Generator's uniform fills an array draw by draw).
"""
from __future__ import annotations

import numpy as np

from kb_common import runs
from kb_common.variants import Stacked, Variants
from kb_common.stamps import NS
from kb_tissue_sim import config
from kb_tissue_sim.batch import BatchContact
from kb_tissue_sim.motion import MotionSample, PhysiologicalMotion, sinusoid_sums

CHUNK = 1000  # periods of noise drawn at once per run (24 kB a run)


class TissueBatch:
    """update(t, tool_p (N,3), tool_v (N,3)) -> BatchContact, as TissueContact.update for each run."""

    def __init__(self, contacts: list):
        c = self.contacts = list(contacts)  # each run's TissueContact: its generator, tracker, motion
        n = len(c)
        self.models = Variants([runs.kind(x.tissue) for x in c], lambda positions: Stacked([c[i].tissue
                                                                                           for i in positions]))
        self.amplitude = np.array([x.noise_amplitude for x in c])
        self.dropout = np.array([x.dropout for x in c], float).reshape(n, 2)
        self._sets(np.array([not x.tracker.exact for x in c], bool),
                   np.array([isinstance(x.motion, PhysiologicalMotion) for x in c], bool))
        if len(self.periodic):
            self.motion_terms = tuple(np.stack(x, axis=-1) for x in zip(*(c[i].motion.terms for i in self.periodic)))
        self._noise = np.empty((n, 0, 3))
        self._rest = None  # (N, 3) m, the tool tips at first contact
        self._last = None  # (t, drive (N,), Fe (N,))
        # each camera's report, as its Tracker last gave it, until the stamp it may change at
        self._held, self._held_at, self._wake = np.zeros((n, 3)), np.zeros(n), np.zeros(n)

    def _sets(self, camera: np.ndarray, periodic: np.ndarray):
        self.camera, self.periodic, self.own_motion = (np.flatnonzero(camera), np.flatnonzero(periodic),
                                                       np.flatnonzero(~periodic))

    def keep(self, idx):
        idx = np.asarray(idx, int)
        n = len(self.contacts)
        self.contacts = [self.contacts[i] for i in idx]
        self.models.keep(idx)
        camera, periodic = np.zeros(n, bool), np.zeros(n, bool)
        camera[self.camera], periodic[self.periodic] = True, True
        if len(self.periodic):  # the kept periodic runs' terms (their places among the periodic runs)
            self.motion_terms = tuple(x[..., (np.cumsum(periodic) - 1)[idx[periodic[idx]]]] for x in self.motion_terms)
        self._sets(camera[idx], periodic[idx])
        self.amplitude, self.dropout, self._noise = self.amplitude[idx], self.dropout[idx], self._noise[idx]
        self._held, self._held_at, self._wake = self._held[idx], self._held_at[idx], self._wake[idx]
        if self._rest is not None:
            self._rest = self._rest[idx]
            t, drive, f_e = self._last
            self._last = (t, drive[idx], f_e[idx])

    def _motion(self, t: float) -> tuple:
        """PhysiologicalMotion.sample over its runs; any other motion (a replay, VariableMotion), run by run."""
        if not len(self.own_motion):
            return tuple(x.T for x in sinusoid_sums(self.motion_terms, t))
        out = tuple(np.empty((len(self.contacts), 3)) for _ in range(3))
        if len(self.periodic):
            for x, periodic in zip(out, sinusoid_sums(self.motion_terms, t)):
                x[self.periodic] = periodic.T
        for i in self.own_motion:  # a replayed file, or a varying rhythm: the run's own
            m = self.contacts[i].motion.sample(t)
            for x, f in zip(out, (m.position, m.velocity, m.acceleration)):
                x[i] = f
        return out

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
        drive = self.models.call("drive", x_c, x_c_dot)
        if self._last is None:
            f_e = np.zeros(len(x_c))  # first contact
        else:
            t0, drive_0, f_0 = self._last
            f_e = self.models.call("step", f_0, drive_0, drive, t - t0)
        self._last = (t, drive, f_e)
        force = np.zeros((len(f_e), 3))
        force[:, 2] = f_e
        measured = force + self._draw_noise()
        measured[(self.dropout[:, 0] <= t) & (t < self.dropout[:, 1])] = np.nan
        tissue = (self._rest + position, velocity, acceleration)
        ns = round(t * NS)
        tracked_at = np.full(len(f_e), ns / NS)  # an exact tracker's capture time: t to the ns
        if not len(self.camera):
            return BatchContact(force, measured, *tissue, tracked_at)
        for i in self.camera[ns >= self._wake[self.camera]]:  # the cameras whose report may change: their Tracker
            tracker = self.contacts[i].tracker
            self._held[i] = tracker.update(ns, MotionSample(*(x[i] for x in tissue))).position
            self._held_at[i], self._wake[i] = tracker.sample_ns / NS, tracker.next_change_ns
        tracked = tuple(x.copy() for x in tissue)
        tracked[0][self.camera] = self._held[self.camera]  # a camera reports a held position, no derivatives
        tracked[1][self.camera] = tracked[2][self.camera] = 0.0
        tracked_at[self.camera] = self._held_at[self.camera]
        return BatchContact(force, measured, *tracked, tracked_at)


def make_tissue_batch(vs: list) -> TissueBatch:
    """The tissue_sim dicts of N runs (any mix of models, motions and trackers)."""
    return TissueBatch([config.make_tissue(v) for v in vs])
