"""The tracked tissue point and its contact with the tool: motion, tissue model force, sensor.

The contact normal is world +Z (REP-103, z up): the tool presses down (−Z) on tissue whose
surface point moves by the physiological motion. The tissue point is at the tool tip at the first
update (first contact, t = 0, Fe(0) = 0). Compression along the inward normal (eq. 1):
xc = x + xt = z_tissue − z_tool. The contact is frictionless: the force on the tool is (0, 0, Fe).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kb_common.stamps import NS
from kb_tissue_sim.motion import MotionSample
from kb_tissue_sim.tracker import Tracker


@dataclass(frozen=True)
class ContactSample:
    tissue: MotionSample  # the true tissue point: absolute position (m), velocity, acceleration, world
    tracked: MotionSample  # what the tracker reports of it (tracker.py): the controller's view
    tracked_at: float  # s, when the tracker took the sample it reports (its capture time)
    force: np.ndarray  # true force of the tissue on the tool, N, world (0, 0, Fe)
    measured: np.ndarray  # what the force sensor reads: force + white noise


class TissueContact:
    """update(t, tool_position, tool_velocity) -> ContactSample, once per control period."""

    def __init__(self, tissue, motion, noise_amplitude: float, seed: int,
                 dropout: tuple = (0.0, 0.0), tracker: Tracker | None = None):
        self.tissue = tissue
        self.tracker = tracker or Tracker(0.0, 0.0, 0.0, seed)
        self.dropout = dropout  # [start, end) s of a simulated sensor fault: the reading is NaN
        self.motion = motion
        self.noise_amplitude = noise_amplitude
        self.rng = np.random.default_rng(seed)  # the sensor noise's stream (the batch draws it ahead)
        self._rest = None
        self._last = None  # (t, drive, Fe)

    def update(self, t: float, tool_position: np.ndarray, tool_velocity: np.ndarray) -> ContactSample:
        if self._rest is None:
            self._rest = np.array(tool_position, float)
        m = self.motion.sample(t)
        x_c = self._rest[2] + m.position[2] - tool_position[2]  # eq. 1: xc = x + xt
        x_c_dot = m.velocity[2] - tool_velocity[2]
        drive = self.tissue.drive(x_c, x_c_dot)
        if self._last is None:
            f_e = 0.0  # first contact
        else:
            t0, drive_0, f_0 = self._last
            f_e = self.tissue.step(f_0, drive_0, drive, t - t0)  # eq. 6 or another model (tissue_models)
        self._last = (t, drive, f_e)
        force = np.array([0.0, 0.0, f_e])
        noise = self.rng.uniform(-self.noise_amplitude, self.noise_amplitude, 3)
        tissue = MotionSample(self._rest + m.position, m.velocity, m.acceleration)
        measured = force + noise
        if self.dropout[0] <= t < self.dropout[1]:
            measured = np.full(3, np.nan)
        tracked = self.tracker.update(round(t * NS), tissue)
        return ContactSample(tissue=tissue, tracked=tracked, tracked_at=self.tracker.sample_ns / NS, force=force,
                             measured=measured)
