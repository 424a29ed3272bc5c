"""The nodes of the suite, what each publishes, and what a run records (no rclpy import)."""
from __future__ import annotations

from dataclasses import dataclass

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


W, P, T, A, J = ("geometry_msgs/msg/WrenchStamped", "geometry_msgs/msg/PoseStamped",
                 "geometry_msgs/msg/TwistStamped", "geometry_msgs/msg/AccelStamped", "sensor_msgs/msg/JointState")
CONTROLLER = "adaptive_force_controller"

NODES = (
    NodeInfo("d2m2_plant", "kb_tissue_sim", "d2m2_plant", "kb_tissue_sim.plant_node:D2M2PlantNode",
             world.PLANT_PARAMS, None, (
        ("/clock", "rosgraph_msgs/msg/Clock"), ("/d2m2/ee_pose", P), ("/d2m2/ee_twist", T),
        ("/d2m2/joint_states", J))),
    NodeInfo("tissue_sim", "kb_tissue_sim", "tissue_sim", "kb_tissue_sim.tissue_node:TissueSimNode",
             world.TISSUE_PARAMS, world.check_tissue, (
        ("/tissue/pose", P), ("/tissue/twist", T), ("/tissue/accel", A), ("/tissue/contact_wrench", W),
        ("/force_sensor/wrench_raw", W))),
    NodeInfo("force_filter", "kb_force_control", "force_filter", "kb_force_control.filter_node:ForceFilterNode",
             control.FILTER_PARAMS, None, (
        ("/force_sensor/wrench_filtered", W), ("/force_sensor/wrench_rate", W))),
    NodeInfo("force_reference", "kb_force_control", "force_reference",
             "kb_force_control.reference_node:ForceReferenceNode", control.REFERENCE_PARAMS, control.check_reference, (
                 ("/force_reference", W), ("/force_reference/rate", W), ("/force_reference/accel", W))),
    NodeInfo(CONTROLLER, "kb_force_control", CONTROLLER,
             "kb_force_control.controller_node:AdaptiveForceControllerNode", control.CONTROLLER_PARAMS,
             control.check_controller, (
                 ("/d2m2/wrench_command", W), (f"/{CONTROLLER}/control_input", A),
                 (f"/{CONTROLLER}/parameter_estimates", "std_msgs/msg/Float64MultiArray"))),
)

BY_NAME = {n.name: n for n in NODES}

# Recorded besides the loop topics: live parameter changes and the diagnostics of every node.
EXTRA_TOPICS = (("/parameter_events", "rcl_interfaces/msg/ParameterEvent"),
                ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"))


def loop_topics() -> tuple:
    return tuple(t for n in NODES for t in n.topics)


def recorded_topics() -> tuple:
    return loop_topics() + EXTRA_TOPICS


def publisher_of(topic: str) -> str:
    return next((n.name for n in NODES for t, _ in n.topics if t == topic), "every node")
