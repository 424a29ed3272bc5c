"""Which batch object stands for each part of engine.Loop: a batched twin (numpy over the run axis,
tested equal to the single objects) where one exists, else PerRun over the loops' own objects."""
from __future__ import annotations

from kb_force_control.batch.controller import make_controller_batch
from kb_force_control.batch.kalman import make_filter_batch
from kb_force_control.batch.reference import make_reference_batch
from kb_force_control.batch.tissue_filter import make_tissue_filter_batch
from kb_suite import batch_perrun as per_run
from kb_tissue_sim.batch.plant import PlantBatch
from kb_tissue_sim.batch.tissue import TissueBatch

# part -> PerRun adapter over the engine.Loop attribute of that name
PER_RUN = {"plant": per_run.PerRunPlant, "tissue": per_run.PerRunTissue, "filter": per_run.PerRunFilter,
           "reference": per_run.PerRunReference, "controller": per_run.PerRunController,
           "tissue_filter": per_run.PerRunTissueFilter}


def _of_objects(twin):
    """A twin built from the runs' single objects (the world's: their initial pose and generators)."""
    return lambda objects, values: twin(objects)


def _of_values(builder, node: str):
    """A twin built from the runs' parameters of `node` (the control side's builders)."""
    return lambda objects, values: builder([v[node] for v in values])


# part -> batched twin: twin(the runs' single objects of that part, the runs' parameters), or None
# where the block has none (its PerRun adapter then)
TWINS = {"plant": _of_objects(PlantBatch), "tissue": _of_objects(TissueBatch),
         "filter": _of_values(make_filter_batch, "force_filter"),
         "reference": _of_values(make_reference_batch, "force_reference"),
         "controller": _of_values(make_controller_batch, "adaptive_force_controller"),
         "tissue_filter": _of_values(make_tissue_filter_batch, "adaptive_force_controller")}


def build(loops: list, values: list, failed: per_run.Failures, twins: dict = TWINS) -> dict:
    """The block's parts, by name, of the runs of `loops` (engine.Loop, one per run; values: their parameters)."""
    parts = {}
    for name, adapter in PER_RUN.items():
        objects = [getattr(loop, name) for loop in loops]
        twin = twins[name](objects, values) if name in twins else None
        parts[name] = adapter(objects, failed) if twin is None else twin
    return parts
