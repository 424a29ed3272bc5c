"""Batched twins of the control side: each advances N runs of one structure together,
equal to N single objects (numpy over the leading run axis N; tests in test/test_batch_*.py).

Builders take the runs' per-node parameter dicts (one per run, the dicts the single builders of
kb_force_control.config take): make_filter_batch, make_reference_batch, make_tissue_filter_batch,
make_controller_batch. Every twin has keep(idx): keep those runs, in that order.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BatchMeasurement:
    """cartesian.Measurement over N runs."""
    q: np.ndarray  # (N, 5) joint positions, rad
    v: np.ndarray  # (N, 5) joint velocities, rad/s
    tissue_p: np.ndarray  # (N, 3) tracked tissue point, m, world
    tissue_v: np.ndarray  # (N, 3)
    tissue_a: np.ndarray  # (N, 3)
    force: np.ndarray  # (N, 3) filtered force of the tissue on the tool, N, world
    force_rate: np.ndarray  # (N, 3) N/s
    reference: tuple  # (Fd, Ḟd, F̈d), each (N,)


@dataclass(frozen=True)
class BatchCommand:
    """cartesian.Command over N runs (without the force law's internals)."""
    wrench: np.ndarray  # (N, 6) actuated force (N) and torque (N·m) at the tool tip, world axes
    u_task: np.ndarray  # (N, 5) task acceleration
    theta_hat: np.ndarray  # (N, 3) the estimates used this period

