"""Which batch object stands for each part of engine.Loop: a batched twin (numpy over the run axis,
tested equal to the single objects) where one exists, else PerRun over the loops' own objects."""
from __future__ import annotations

from kb_suite import batch_perrun as per_run
from kb_tissue_sim.batch.plant import PlantBatch
from kb_tissue_sim.batch.tissue import TissueBatch

# part -> PerRun adapter over the engine.Loop attribute of that name
PER_RUN = {"plant": per_run.PerRunPlant, "tissue": per_run.PerRunTissue, "filter": per_run.PerRunFilter,
           "reference": per_run.PerRunReference, "controller": per_run.PerRunController,
           "tissue_filter": per_run.PerRunTissueFilter}
# part -> batched twin, built from the runs' single objects
TWINS = {"plant": PlantBatch, "tissue": TissueBatch}


def build(loops: list, failed: per_run.Failures, twins: dict = TWINS) -> dict:
    """The block's parts, by name, of the runs of `loops` (engine.Loop, one per run)."""
    return {name: (twins[name]([getattr(loop, name) for loop in loops]) if name in twins else
                   adapter([getattr(loop, name) for loop in loops], failed)) for name, adapter in PER_RUN.items()}
