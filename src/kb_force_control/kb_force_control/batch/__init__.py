"""The control side over N runs of one structure (the batch contract, docs/STUDIES.md): each
batch object keeps the runs' state (kb_common.runs) and calls the single objects' own kernels,
tested equal to N single objects (test/test_batch_*.py).

Builders take the runs' per-node parameter dicts (one per run, the dicts the single builders of
kb_force_control.config take): make_filter_batch, make_reference_batch, make_tissue_filter_batch,
make_controller_batch. The controller reads and gives cartesian.Measurement and Command with
(N, …) rows.
"""
from kb_force_control.cartesian import Command as BatchCommand  # noqa: F401 - the batch's names for them
from kb_force_control.cartesian import Measurement as BatchMeasurement  # noqa: F401
