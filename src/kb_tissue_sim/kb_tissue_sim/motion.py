"""Physiological motion of the tracked tissue point: respiration plus heartbeat (Fig. 4), or a replay.

A motion maps time t (s) to position, velocity and acceleration (each a 3-vector in m, m/s,
m/s², world frame), all zero-position at t = 0: the tissue is at rest position at first contact.
"""
from __future__ import annotations

import os
import stat
import warnings
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np


MAX_CSV_BYTES = 16 * 2**20  # a replayed motion's CSV: its rows of four numbers in full precision, and more
MAX_CSV_ROWS = 200_000  # rows of t,x,y,z: 200 s sampled at 1 kHz (the spline's memory and build time grow with them)


@dataclass(frozen=True)
class MotionSample:
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class MotionTerms(NamedTuple):
    """PhysiologicalMotion's sinusoids (K of them): angular frequency (K, 1), amplitude and phase
    (K, 3), the sine of the phase; with a trailing run axis when stacked (kb_common.runs)."""
    w: np.ndarray
    amp: np.ndarray
    phase: np.ndarray
    sin_phase_0: np.ndarray


@dataclass(frozen=True)
class PhysiologicalMotion:
    """Sum of a respiration sinusoid and a heartbeat with harmonics, per axis.

    x(t) = Σ_i A_i·sin(2π·f_i·t + φ_i) − x(0), with one respiration term and, for the heart,
    harmonic n at frequency n·f_heart with amplitude heart_amplitude·heart_harmonics[n-1].
    """
    respiration_frequency: float  # Hz
    respiration_amplitude: tuple  # m, per axis (x, y, z)
    respiration_phase: tuple  # rad, per axis
    heart_frequency: float  # Hz
    heart_amplitude: tuple  # m, per axis
    heart_phase: tuple  # rad, per axis
    heart_harmonics: tuple  # relative amplitude of harmonics 1, 2, ...

    @cached_property
    def terms(self) -> "MotionTerms":
        """Every sinusoid as arrays: angular frequency (K, 1), amplitude and phase (K, 3), and the
        sine of the phase (the position at t = 0)."""
        w = [2 * np.pi * self.respiration_frequency]
        amp = [np.asarray(self.respiration_amplitude, float)]
        phase = [np.asarray(self.respiration_phase, float)]
        for n, weight in enumerate(self.heart_harmonics, start=1):
            w.append(2 * np.pi * n * self.heart_frequency)
            amp.append(weight * np.asarray(self.heart_amplitude, float))
            phase.append(n * np.asarray(self.heart_phase, float))
        w, amp, phase = np.array(w)[:, None], np.array(amp), np.array(phase)
        return MotionTerms(w, amp, phase, np.sin(phase))

    def sample(self, t: float) -> MotionSample:
        return MotionSample(*sinusoid_sums(self.terms, t))


def sinusoid_sums(terms: tuple, t: float) -> tuple:
    """Position, velocity and acceleration (3,) at t of PhysiologicalMotion.terms, or (3, N) of N
    runs' terms stacked on a trailing run axis (kb_common.runs)."""
    w, amp, phase, sin_phase_0 = terms
    arg = w * t + phase
    sin, cos = np.sin(arg), np.cos(arg)
    return (amp * (sin - sin_phase_0)).sum(axis=0), (amp * w * cos).sum(axis=0), -(amp * (w * w) * sin).sum(axis=0)


def _oscillation(amplitude, theta, theta_dot, theta_ddot, depth=(1.0, 0.0, 0.0)) -> tuple:
    """(y, ẏ, ÿ) of y = d·A·sin θ (A (3,) per axis) from θ, d and their first two derivatives."""
    d, d_dot, d_ddot = depth
    sin, cos = np.sin(theta), np.cos(theta)
    return (amplitude * d * sin, amplitude * (d_dot * sin + d * cos * theta_dot),
            amplitude * (d_ddot * sin + 2 * d_dot * cos * theta_dot + d * (cos * theta_ddot - sin * theta_dot ** 2)))


class VariableMotion:
    """PhysiologicalMotion's sinusoids on a heart and a respiration that vary (kb_tissue_sim.rhythm):
    heartbeat harmonic n at phase 2π·n·c_h(t) + n·φ_h, respiration d(t)·A·sin(2π·c_r(t) + φ_r),
    c_h and c_r the two rhythms' cycle counts, d the breath's depth; minus the position at t = 0.
    A rhythm of frequency 0 is given as 0 (no Rhythm): its count stays 0, as PhysiologicalMotion's."""

    def __init__(self, base: PhysiologicalMotion, heart, respiration):
        self.base, self.heart, self.respiration = base, heart, respiration
        self._origin = np.zeros(3)
        self._origin = self.sample(0.0).position

    def _terms(self, t: float):
        b = self.base
        c, c_dot, c_ddot = self.respiration.count(t) if self.respiration else (0.0, 0.0, 0.0)
        depth = self.respiration.depth(c, c_dot, c_ddot) if self.respiration else (1.0, 0.0, 0.0)
        two_pi = 2 * np.pi
        yield _oscillation(np.asarray(b.respiration_amplitude, float), two_pi * c + np.asarray(b.respiration_phase),
                           two_pi * c_dot, two_pi * c_ddot, depth)
        c, c_dot, c_ddot = self.heart.count(t) if self.heart else (0.0, 0.0, 0.0)
        for n, weight in enumerate(b.heart_harmonics, start=1):
            yield _oscillation(weight * np.asarray(b.heart_amplitude, float),
                               two_pi * n * c + n * np.asarray(b.heart_phase, float), two_pi * n * c_dot,
                               two_pi * n * c_ddot)

    def sample(self, t: float) -> MotionSample:
        p, v, a = (sum(x) for x in zip(*self._terms(t)))
        return MotionSample(p - self._origin, v, a)


def _header_lines(path: str) -> int:
    """How many lines to skip: up to a first data line of four names (a header), else none."""
    with open(path, encoding="utf-8-sig") as f:
        for n, line in enumerate(f, start=1):
            fields = [x.strip() for x in line.split("#")[0].split(",")]
            if fields == [""]:
                continue
            is_names = len(fields) == 4 and all(x and not _is_number(x) for x in fields)
            return n if is_names else 0
    return 0


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


class ReplayedMotion:
    """A user's recorded motion (CSV of t,x,y,z in s and m), interpolated by a C2 cubic spline.

    Positions are taken relative to the first sample. Past the last sample the point holds still.
    """

    def __init__(self, t: np.ndarray, xyz: np.ndarray):
        from scipy.interpolate import CubicSpline

        t = np.asarray(t, float)
        xyz = np.asarray(xyz, float)
        if t.ndim != 1 or xyz.shape != (t.size, 3) or t.size < 4:
            raise ValueError("motion replay needs at least 4 rows of t,x,y,z")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(xyz))):
            raise ValueError("motion replay has non-finite values")
        if np.any(np.diff(t) <= 0):
            raise ValueError("motion replay times must increase strictly")
        self._t0, self._t1 = t[0], t[-1]
        self._spline = CubicSpline(t - t[0], xyz - xyz[0])
        self._end = self._spline(self._t1 - self._t0)

    @classmethod
    def from_csv(cls, path: str) -> "ReplayedMotion":
        """Rows of t,x,y,z (s, m); `#` comments, and a header line of four names (t,x,y,z), are skipped.
        A file past MAX_CSV_BYTES (or not a regular file) is refused before it is read, one past
        MAX_CSV_ROWS rows once one row more has been read."""
        try:
            info = os.stat(path)
            if not stat.S_ISREG(info.st_mode):  # /dev/zero, a pipe: no end to read to
                raise ValueError("it is not a regular file")
            if info.st_size > MAX_CSV_BYTES:  # before a byte is parsed
                raise ValueError(f"it is {info.st_size} bytes, past the limit of {MAX_CSV_BYTES} "
                                 "(kb_tissue_sim.motion.MAX_CSV_BYTES)")
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # numpy warns of an empty file; the check below says it
                rows = np.loadtxt(path, delimiter=",", comments="#", ndmin=2, skiprows=_header_lines(path),
                                  encoding="utf-8-sig", max_rows=MAX_CSV_ROWS + 1)
        except (OSError, ValueError) as err:
            raise ValueError(f"cannot read motion CSV {path}: {err}") from None
        if len(rows) > MAX_CSV_ROWS:
            raise ValueError(f"motion CSV {path} has more than {MAX_CSV_ROWS} rows, past the limit "
                             "(kb_tissue_sim.motion.MAX_CSV_ROWS)")
        if rows.size == 0:
            raise ValueError(f"motion CSV {path} has no rows of t,x,y,z")
        if rows.shape[1] != 4:
            raise ValueError(f"motion CSV {path} must have 4 columns t,x,y,z, has {rows.shape[1]}")
        return cls(rows[:, 0], rows[:, 1:])

    def sample(self, t: float) -> MotionSample:
        if t >= self._t1 - self._t0:
            return MotionSample(self._end.copy(), np.zeros(3), np.zeros(3))
        return MotionSample(self._spline(t), self._spline(t, 1), self._spline(t, 2))
