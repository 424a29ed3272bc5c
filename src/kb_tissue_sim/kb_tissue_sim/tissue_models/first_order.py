"""The exact step of a first-order lag, shared by the tissue models with memory (Kelvin-Boltzmann, Maxwell)."""
from __future__ import annotations

import math

import numpy as np


def lag_step(f: float, drive_0: float, drive_1: float, dt: float, tau: float) -> float:
    """F after dt: exact solution of tau·Ḟ + F = g(t) for g linear from drive_0 to drive_1 over dt.

    Clamped at 0: the tool leaving the tissue feels no force (unilateral contact). Floats for one
    run, (N,) arrays for runs (kb_tissue_sim.batch.tissue): numpy's exp either way, so that a run
    and its batched run are the same to the bit whatever SIMD kernel the CPU gives numpy (a last
    bit of the decay moves F by |slope_lag|/|F| times as much when tau is long against dt).
    """
    decay = np.exp(-dt / tau)
    slope_lag = tau * (drive_1 - drive_0) / dt
    f_next = drive_1 - slope_lag + (f - drive_0 + slope_lag) * decay
    return np.maximum(f_next, 0.0)


def positive(model: str, **values) -> None:
    """ValueError naming the first parameter of model that is not finite and > 0."""
    for name, value in values.items():
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{model} parameter {name} must be finite and > 0, got {value}")
