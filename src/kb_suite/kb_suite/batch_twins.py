"""Which batch object stands for each part of engine.Loop: a batched twin (numpy over the run axis,
tested equal to the single objects) where one exists, else PerRun over the loops' own objects.

A part whose twin needs some parameters equal in its runs (VARIANTS) is one twin per variant
among the block's runs (kb_common.variants); if one variant has no twin, the part runs run by
run (PerRun) for all its runs. The other parts' twins mix their runs' variants themselves (the
force laws, the tissue models, the trackers, the command delays).
"""
from __future__ import annotations

from kb_common.variants import Variants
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


def _filter_variant(v: dict) -> tuple:
    c = v["adaptive_force_controller"]
    return c["tissue_filter_mode"], c["tissue_filter_bandwidth"] == 0  # 0: a pass-through, else an observer


# part -> a run's variant (from its parameters): what the part's twin needs equal in its runs
VARIANTS = {"reference": lambda v: v["force_reference"]["profile"] == "steps",  # else sinusoids
            "tissue_filter": _filter_variant}


class VariantsPart:
    """A part's runs of several variants, one twin each: a method's (N, ...) arguments split by
    variant, its results gathered into the block's arrays."""

    def __init__(self, variants: Variants):
        self.variants = variants

    def keep(self, idx):
        self.variants.keep(idx)

    def __getattr__(self, method):
        return lambda *args: self.variants.call(method, *args)


def _twin(name: str, objects: list, values: list, twins: dict):
    """The part's twin of these runs, or None (PerRun then)."""
    if name not in twins:
        return None
    if name not in VARIANTS or len({VARIANTS[name](v) for v in values}) == 1:
        return twins[name](objects, values)
    variants = Variants([VARIANTS[name](v) for v in values],
                        lambda positions: twins[name]([objects[i] for i in positions], [values[i] for i in positions]))
    return VariantsPart(variants) if all(twin is not None for _, twin in variants.parts) else None


def build(loops: list, values: list, failed: per_run.Failures, twins: dict = TWINS) -> dict:
    """The block's parts, by name, of the runs of `loops` (engine.Loop, one per run; values: their parameters)."""
    parts = {}
    for name, adapter in PER_RUN.items():
        objects = [getattr(loop, name) for loop in loops]
        twin = _twin(name, objects, values, twins)
        parts[name] = adapter(objects, failed) if twin is None else twin
    return parts
