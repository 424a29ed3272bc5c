"""The tissue tracker: what a camera or a motion estimator reports of the tissue point.

It samples the true position at `rate` Hz (0: every control period), adds white Gaussian noise
of standard deviation `noise` m per axis (seeded), and delivers each sample `delay` s later; the
controller gets the newest delivered sample, held between samples. Before the first delivery it
reports the position at first contact (t = 0, registered without noise). A tracker that samples
every period, without noise or delay, is exact: it reports the true position, velocity and
acceleration (the paper's assumption). Any other reports the position only; its velocity and
acceleration are those of the held signal, zero: the controller estimates them
(kb_force_control.tissue_filter).
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from kb_common.stamps import NS
from kb_tissue_sim.motion import MotionSample

_ZERO = np.zeros(3)


class Tracker:
    def __init__(self, rate: float, noise: float, delay: float, seed: int):
        self.rate = rate  # Hz; 0: every period
        self.noise = noise  # m, standard deviation per axis
        self.delay_ns = round(delay * NS)
        self.exact = rate == 0.0 and noise == 0.0 and self.delay_ns == 0
        self._rng = np.random.default_rng([seed, 1])  # a stream of its own: the sensor noise stays the same
        self._next_ns = 0  # when the next sample is taken
        self._in_transit = deque()  # (delivery ns, capture ns, measured position)
        self._held = None
        self.sample_ns = 0  # the capture time of the sample reported (a driver stamps it with this)

    @property
    def next_change_ns(self) -> float:
        """The first period stamp at which update may report anything new (a sample taken or
        delivered); before it, update reports the sample it holds."""
        return min(self._next_ns, self._in_transit[0][0] if self._in_transit else math.inf)

    def update(self, ns: int, true: MotionSample) -> MotionSample:
        """What the tracker reports at the period stamped ns, given the true tissue point then."""
        if self.exact:
            self.sample_ns = ns
            return true
        if self._held is None:
            self._held = np.array(true.position, float)
        if ns >= self._next_ns:
            self._in_transit.append((ns + self.delay_ns, ns, true.position + self._rng.normal(0.0, self.noise, 3)))
            self._next_ns = ns + 1 if self.rate == 0.0 else round((math.floor(ns * self.rate / NS) + 1) * NS / self.rate)
        while self._in_transit and self._in_transit[0][0] <= ns:
            _, self.sample_ns, self._held = self._in_transit.popleft()
        return MotionSample(self._held, _ZERO, _ZERO)
