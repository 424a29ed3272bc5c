"""Batched twins of the simulated world (the batch contract in docs/STUDIES.md): the plant
with its robot guard and command delay, and the tissue contact, each over a leading run axis N,
tested equal to N single objects (kb_tissue_sim/test/test_batch_world.py). Builders:
plant.make_plant_batch(vs), tissue.make_tissue_batch(vs), the runs' dicts of d2m2_plant and
tissue_sim; BatchContact is what the tissue gives a period."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kb_common import runs


@dataclass(frozen=True)
class BatchContact(runs.Rows):
    force: np.ndarray  # (N, 3) true force of the tissue on the tool, N
    measured: np.ndarray  # (N, 3) the sensor's reading (NaN in a dropout)
    tracked_p: np.ndarray  # (N, 3) what the tracker reports: position, m
    tracked_v: np.ndarray  # (N, 3) m/s
    tracked_a: np.ndarray  # (N, 3) m/s²
    tracked_at: np.ndarray  # (N,) s, when the tracker took the sample it reports

