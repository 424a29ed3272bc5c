"""The tissue models tissue_sim can simulate, by the name `tissue_sim.model` gives.

Each has drive(xc, ẋc) and step(F, drive_0, drive_1, dt) -> F (>= 0): TissueContact calls them
once a period with the compression xc (m) and its rate (m/s) along the inward contact normal.
"""
from __future__ import annotations

from kb_tissue_sim.tissue_models import elastic, hunt_crossley, kelvin_boltzmann, kelvin_voigt, maxwell

_MODULES = (kelvin_boltzmann, kelvin_voigt, maxwell, hunt_crossley, elastic)
CLASSES = {
    kelvin_boltzmann.NAME: kelvin_boltzmann.KelvinBoltzmann, kelvin_voigt.NAME: kelvin_voigt.KelvinVoigt,
    maxwell.NAME: maxwell.Maxwell, hunt_crossley.NAME: hunt_crossley.HuntCrossley, elastic.NAME: elastic.Elastic,
}
NAMES = tuple(m.NAME for m in _MODULES)  # the default first
PARAMS = tuple(p for m in _MODULES for p in m.PARAMS)


def make_model(v: dict):
    """The model v["model"] names, from its own parameters in v; ValueError if they are not physical."""
    return CLASSES[v["model"]].from_values(v)
