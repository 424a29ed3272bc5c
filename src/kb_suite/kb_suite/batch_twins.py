"""Which batch object stands for each part of engine.Loop: a batched twin (numpy over the run axis,
tested equal to the single objects) where one exists, else PerRun over the loops' own objects."""
from __future__ import annotations

from kb_suite import batch_perrun as per_run

# part -> (engine.Loop attribute, PerRun adapter)
PARTS = {"plant": ("plant", per_run.PerRunPlant), "tissue": ("tissue", per_run.PerRunTissue),
         "filter": ("filter", per_run.PerRunFilter), "reference": ("reference", per_run.PerRunReference),
         "controller": ("controller", per_run.PerRunController),
         "tissue_filter": ("tissue_filter", per_run.PerRunTissueFilter)}


def build(loops: list, values: list, failed: per_run.Failures) -> dict:
    """The block's parts, by name (PARTS), of the runs of `loops` (engine.Loop, one per run)."""
    return {name: adapter([getattr(loop, attr) for loop in loops], failed) for name, (attr, adapter) in PARTS.items()}
