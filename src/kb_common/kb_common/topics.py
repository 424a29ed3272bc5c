"""The suite's contract on the wire: every topic's name and type, written once (no rclpy import).

Nodes, the runner, the recorder, the in-process engine's bag and the analysis import these names;
a real robot driver or force sensor that replaces a node publishes the same names and types.
Types are rosbags-style names ("package/msg/Type"); `kb_common.msgs.message_class` gives the
rclpy class.
"""
from __future__ import annotations

WRENCH = "geometry_msgs/msg/WrenchStamped"
POSE = "geometry_msgs/msg/PoseStamped"
TWIST = "geometry_msgs/msg/TwistStamped"
ACCEL = "geometry_msgs/msg/AccelStamped"
JOINTS = "sensor_msgs/msg/JointState"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
ARRAY = "std_msgs/msg/Float64MultiArray"
HEADER = "std_msgs/msg/Header"

CONTROLLER = "adaptive_force_controller"  # the controller node's name (its ~/ topics below)

# d2m2_plant: the robot, the sim-time master
CLOCK = "/clock"
EE_POSE = "/d2m2/ee_pose"
EE_TWIST = "/d2m2/ee_twist"
JOINT_STATES = "/d2m2/joint_states"
# tissue_sim: the tissue point, the true contact force, the sensor
TISSUE_POSE = "/tissue/pose"
TISSUE_TWIST = "/tissue/twist"
TISSUE_ACCEL = "/tissue/accel"
CONTACT_WRENCH = "/tissue/contact_wrench"
# the tissue tracker's report (the controller's view of the tissue point; the three above are the truth)
TRACKER_POSE = "/tissue/tracker/pose"
TRACKER_TWIST = "/tissue/tracker/twist"
TRACKER_ACCEL = "/tissue/tracker/accel"
WRENCH_RAW = "/force_sensor/wrench_raw"
# force_filter
WRENCH_FILTERED = "/force_sensor/wrench_filtered"
WRENCH_RATE = "/force_sensor/wrench_rate"
# force_reference
REFERENCE = "/force_reference"
REFERENCE_RATE = "/force_reference/rate"
REFERENCE_ACCEL = "/force_reference/accel"
# adaptive_force_controller
WRENCH_COMMAND = "/d2m2/wrench_command"
CONTROL_INPUT = f"/{CONTROLLER}/control_input"
PARAMETER_ESTIMATES = f"/{CONTROLLER}/parameter_estimates"
# every node
DIAGNOSTICS = "/diagnostics"
PARAMETER_EVENTS = "/parameter_events"
# the lock-step protocol (kb_common.lockstep): readiness at start, the recorder's progress, re-send requests
READY = "/kb/ready"
RECORDED = "/kb/recorded"
RESEND = "/kb/resend"

# a bag's custom_data (rosbag2 metadata.yaml): every node's parameters, the run's options (YAML text)
PARAMETERS_KEY = "kb.parameters"
RUN_KEY = "kb.run"

# the keys of a /diagnostics status that the analysis reads as a run's security findings, "KEY N":
# a foreign publisher (any node's status, and kb_run's), a second holder of a suite node name or
# service (kb_run's status, named RUNNER, written into the bag by its recorder)
FOREIGN_KEY = "foreign publisher"
SQUATTER_KEY = "squatter"
RUNNER = "kb_run"
HARDWARE_ID = "kb_force_control_suite"  # every status's hardware_id

# what each node publishes each period, in loop order: (topic, type)
PUBLISHES = {
    "d2m2_plant": ((CLOCK, CLOCK_TYPE), (EE_POSE, POSE), (EE_TWIST, TWIST), (JOINT_STATES, JOINTS)),
    "tissue_sim": ((TISSUE_POSE, POSE), (TISSUE_TWIST, TWIST), (TISSUE_ACCEL, ACCEL), (TRACKER_POSE, POSE),
                   (TRACKER_TWIST, TWIST), (TRACKER_ACCEL, ACCEL), (CONTACT_WRENCH, WRENCH), (WRENCH_RAW, WRENCH)),
    "force_filter": ((WRENCH_FILTERED, WRENCH), (WRENCH_RATE, WRENCH)),
    "force_reference": ((REFERENCE, WRENCH), (REFERENCE_RATE, WRENCH), (REFERENCE_ACCEL, WRENCH)),
    CONTROLLER: ((WRENCH_COMMAND, WRENCH), (CONTROL_INPUT, ACCEL), (PARAMETER_ESTIMATES, ARRAY)),
}

# what each node waits for each period, in the order the loop produces it
SUBSCRIBES = {
    "d2m2_plant": (WRENCH_COMMAND, CONTACT_WRENCH),
    "tissue_sim": (EE_POSE, EE_TWIST),
    "force_filter": (WRENCH_RAW,),
    "force_reference": (CLOCK,),
    CONTROLLER: (JOINT_STATES, TISSUE_POSE, TISSUE_TWIST, TISSUE_ACCEL, WRENCH_FILTERED, WRENCH_RATE, REFERENCE,
                 REFERENCE_RATE, REFERENCE_ACCEL),
}

RECORDER = "kb_recorder"  # kb_run's recorder node
# who publishes the lock-step loop's control topics (kb_common.lockstep)
CONTROL_PUBLISHERS = {
    READY: ("tissue_sim", "force_filter", "force_reference", CONTROLLER, RECORDER),
    RESEND: ("d2m2_plant", "tissue_sim", "force_filter", "force_reference", CONTROLLER),
    RECORDED: (RECORDER,),
}

# recorded besides the loop topics: live parameter changes and every node's diagnostics
EXTRA = ((PARAMETER_EVENTS, "rcl_interfaces/msg/ParameterEvent"),
         (DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray"))


def loop_topics() -> tuple:
    """Every loop topic with its type, in loop order."""
    return tuple(t for topics in PUBLISHES.values() for t in topics)


def publisher_of(topic: str) -> str:
    """The node of the suite that publishes topic each period ('every node' for the extras)."""
    return next((node for node, topics in PUBLISHES.items() for t, _ in topics if t == topic), "every node")


def publishers_of(topic: str) -> tuple:
    """The nodes of the suite that may publish topic: a loop topic's one, or a control topic's."""
    return CONTROL_PUBLISHERS.get(topic) or (publisher_of(topic),)


def type_of(topic: str) -> str:
    return dict(loop_topics() + EXTRA)[topic]
