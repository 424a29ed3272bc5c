"""The nodes of the suite, what each publishes, and what a run records (no rclpy import)."""
from __future__ import annotations

from dataclasses import dataclass

from kb_common import topics
from kb_common.topics import CONTROLLER
from kb_force_control import config as control
from kb_tissue_sim import config as world


@dataclass(frozen=True)
class NodeInfo:
    name: str
    package: str
    executable: str
    node_class: str  # "module:Class", for composed nodes (kb_run --engine composed, kb_composed)
    specs: tuple
    check: object  # cross-parameter check, or None
    topics: tuple  # (topic, rosbags msgtype) it publishes each period, in loop order


NODES = (
    NodeInfo("d2m2_plant", "kb_tissue_sim", "d2m2_plant", "kb_tissue_sim.plant_node:D2M2PlantNode",
             world.PLANT_PARAMS, world.check_plant, topics.PUBLISHES["d2m2_plant"]),
    NodeInfo("tissue_sim", "kb_tissue_sim", "tissue_sim", "kb_tissue_sim.tissue_node:TissueSimNode",
             world.TISSUE_PARAMS, world.check_tissue, topics.PUBLISHES["tissue_sim"]),
    NodeInfo("force_filter", "kb_force_control", "force_filter", "kb_force_control.filter_node:ForceFilterNode",
             control.FILTER_PARAMS, None, topics.PUBLISHES["force_filter"]),
    NodeInfo("force_reference", "kb_force_control", "force_reference",
             "kb_force_control.reference_node:ForceReferenceNode", control.REFERENCE_PARAMS, control.check_reference,
             topics.PUBLISHES["force_reference"]),
    NodeInfo(CONTROLLER, "kb_force_control", CONTROLLER,
             "kb_force_control.controller_node:AdaptiveForceControllerNode", control.CONTROLLER_PARAMS,
             control.check_controller, topics.PUBLISHES[CONTROLLER]),
)

BY_NAME = {n.name: n for n in NODES}

EXTRA_TOPICS = topics.EXTRA
loop_topics = topics.loop_topics
publisher_of = topics.publisher_of


def recorded_topics() -> tuple:
    return loop_topics() + EXTRA_TOPICS
