"""Parameters of the simulated world's nodes (names, defaults, units, ranges) and builders.

Shared by the ROS nodes and the in-process engine; defaults are the paper's scenario.
"""
from __future__ import annotations

from kb_common.loop_params import CONTROL_RATE, FRAME_ID, REALTIME, RUN_ID
from kb_common.spec import ConfigError, Param
from kb_tissue_sim.motion import PhysiologicalMotion, ReplayedMotion, VariableMotion
from kb_tissue_sim.rhythm import Rhythm
from kb_tissue_sim.plant import Plant
from kb_tissue_sim.robot_guard import GuardLimits, RobotGuard
from kb_tissue_sim.tissue import TissueContact
from kb_tissue_sim.tracker import Tracker
from kb_tissue_sim import tissue_models

PLANT_PARAMS = (
    CONTROL_RATE,
    FRAME_ID,
    RUN_ID,
    REALTIME,
    Param("substeps", 1, "RK4 integration steps per control period (1 gives the contact force of 10: "
          "docs/results/benchmarks.md)", 1, 1000, read_only=True),
    Param("initial_tip_position", [0.4, 0.0, 0.15],
          "tool-tip position at t = 0, the first contact with the tissue, m (world)", -1.0, 1.0, read_only=True),
    Param("duration", 0.0, "sim time at which the plant stops stepping, s; 0: until stopped (read-only: the "
          "runner checks the run against it)", 0.0, 1e6, read_only=True),
    Param("command_timeout", 5.0,
          "wall-clock s without the current period's command and contact force before the plant "
          "ends the run with an error", 0.05, 600.0),
    Param("wait_for_nodes", "", "comma-separated node names that must announce themselves ready on /kb/ready "
          "with this node's run_id before the first period", read_only=True),
    Param("record_window", 0, "periods the recorder may be behind (/kb/recorded) before the plant waits for it, "
          "in lock-step; 0: no recorder to wait for", 0, 100000, read_only=True),
    # the robot's own limits (robot_guard.py), read-only: no participant on the graph can loosen them
    Param("max_force", 40.0, "the robot's own limit on the commanded force at the tool tip (norm), N: a larger "
          "command is clipped and counted", 0.1, 1e4, read_only=True),
    Param("max_torque", 10.0, "the robot's own limit on the commanded torque at the tool tip (norm), N·m",
          0.01, 1e4, read_only=True),
    Param("contact_force_limit", 8.2, "true contact force above which the robot's guard retracts and holds for "
          "the rest of the run, N (the force then stays below 8.5 N: docs/SAFETY.md)", 0.1, 100.0, read_only=True),
    Param("guard_horizon", 0.02, "the guard trips when the contact force predicted this far ahead from its rate "
          "passes contact_force_limit, s", 0.0, 1.0, read_only=True),
    Param("max_speed", 0.5, "tool-tip speed above which the robot's guard retracts and holds, m/s (the paper "
          "scenario's largest is 0.082 m/s)", 0.01, 10.0, read_only=True),
    Param("guard_release_force", 0.5, "the guard's stop retracts until the contact force is below this, N",
          0.0, 100.0, read_only=True),
    Param("guard_retract_speed", 0.05, "retract speed of the guard's stop along +Z, m/s", 0.001, 1.0,
          read_only=True),
    Param("guard_clearance", 0.02, "the guard's stop holds this far above the point of release, m", 0.0, 0.5,
          read_only=True),
    Param("command_delay", 0, "actuation delay, whole control periods: the plant applies the command of "
          "period t - command_delay (zero before)", 0, 1000, read_only=True),
)

_AXES = "per axis x, y, z"
TISSUE_PARAMS = (
    CONTROL_RATE,
    FRAME_ID,
    RUN_ID,
    REALTIME,
    Param("model", tissue_models.NAMES[0], "tissue model: each has its parameters under its name "
          "(kelvin_boltzmann: alpha, beta, gamma)", choices=tissue_models.NAMES, read_only=True),
    *tissue_models.PARAMS,
    Param("respiration_frequency", 0.25, "respiration frequency, Hz", 0.0, 5.0, read_only=True),
    Param("respiration_amplitude", [0.003, 0.001, 0.003], f"respiration amplitude, m, {_AXES}", -0.05, 0.05,
          read_only=True),
    Param("respiration_phase", [0.0, 1.0, 0.5], f"respiration phase, rad, {_AXES}", -7.0, 7.0, read_only=True),
    Param("heart_frequency", 1.2, "heartbeat frequency, Hz", 0.0, 5.0, read_only=True),
    Param("heart_amplitude", [0.002, 0.0007, 0.002], f"heartbeat fundamental amplitude, m, {_AXES}", -0.05, 0.05,
          read_only=True),
    Param("heart_phase", [0.0, 0.6, 0.3], f"heartbeat phase, rad, {_AXES}", -7.0, 7.0, read_only=True),
    Param("heart_harmonics", [1.0, 0.4, 0.2], "relative amplitude of heartbeat harmonics 1, 2, ...", -10.0, 10.0,
          read_only=True),
    Param("heart_rate_variability", 0.0, "heart-rate variability: standard deviation of the beat-to-beat interval, "
          "relative to 1/heart_frequency (seeded by seed; 0: a metronome, the paper's)", 0.0, 0.5, read_only=True),
    Param("ectopic_beat_rate", 0.0, "probability per beat of a premature beat (0.65 of an interval) and its "
          "compensatory pause", 0.0, 0.5, read_only=True),
    Param("respiration_variability", 0.0, "standard deviation of the breath-to-breath period, relative to "
          "1/respiration_frequency", 0.0, 0.5, read_only=True),
    Param("respiration_depth_variability", 0.0, "standard deviation of each breath's depth (amplitude), relative",
          0.0, 0.5, read_only=True),
    Param("motion_csv", "", "replay this CSV of t,x,y,z (s, m) instead of the synthetic motion; '': synthetic",
          read_only=True),
    Param("noise_amplitude", 0.01, "force sensor white noise, uniform in ±this, N", 0.0, 10.0),
    Param("seed", 1, "seed of the sensor noise", 0, 2**31 - 1, read_only=True),
    Param("tracking_rate", 0.0, "tissue tracker sample rate, Hz; 0: every control period (exact with no noise "
          "and no delay)", 0.0, 20000.0, read_only=True),
    Param("tracking_noise", 0.0, "tissue tracker white noise, standard deviation per axis, m (seeded by seed)",
          0.0, 0.01, read_only=True),
    Param("tracking_delay", 0.0, "tissue tracker latency: a sample reaches the controller this much later, s",
          0.0, 1.0, read_only=True),
    Param("sensor_dropout", [0.0, 0.0], "fault injection: the sensor reads NaN for sim times in [start, end), s; "
          "[0, 0]: never", 0.0, 1e6),
)


VARIABILITY = ("heart_rate_variability", "ectopic_beat_rate", "respiration_variability",
               "respiration_depth_variability")  # all 0: the paper's periodic motion


def check_tissue(v: dict) -> str | None:
    lengths = [len(v[n]) for n in ("respiration_amplitude", "respiration_phase", "heart_amplitude", "heart_phase")]
    if any(n != 3 for n in lengths):
        return "respiration_* and heart_* amplitude and phase must each have 3 values (x, y, z)"
    for name, frequency in (("heart_rate_variability", "heart_frequency"), ("ectopic_beat_rate", "heart_frequency"),
                            ("respiration_variability", "respiration_frequency"),
                            ("respiration_depth_variability", "respiration_frequency")):
        if v[name] > 0.0 and v[frequency] == 0.0:
            return f"{name} needs {frequency} > 0"
    if len(v["sensor_dropout"]) != 2:
        return "sensor_dropout must be [start, end] in s"
    if v["motion_csv"]:  # read now, so that a bad file is refused before any node starts
        try:
            ReplayedMotion.from_csv(v["motion_csv"])
        except ValueError as err:
            return f"motion_csv: {err}"
    return None


def built(make, v: dict, context: str = ""):
    """make(v) for a node's start: a ValueError becomes a ConfigError (exit 2, one line)."""
    try:
        return make(v)
    except ValueError as err:
        raise ConfigError(f"{context}{err}") from None


def make_plant(v: dict) -> Plant:
    if len(v["initial_tip_position"]) != 3:
        raise ValueError("initial_tip_position must have 3 values (x, y, z)")
    return Plant(v["initial_tip_position"], 1.0 / v["control_rate"], v["substeps"], guard=make_guard(v),
                 command_delay=v["command_delay"])


def check_plant(v: dict) -> str | None:
    if not v["guard_release_force"] < v["contact_force_limit"]:
        return "guard_release_force must be below contact_force_limit"
    return None


def make_guard(v: dict) -> RobotGuard:
    return RobotGuard(GuardLimits(v["max_force"], v["max_torque"], v["contact_force_limit"], v["guard_horizon"], v["max_speed"],
                                  v["guard_release_force"], v["guard_retract_speed"], v["guard_clearance"]))


def make_motion(v: dict):
    if v["motion_csv"]:
        return ReplayedMotion.from_csv(v["motion_csv"])
    base = PhysiologicalMotion(
        respiration_frequency=v["respiration_frequency"], respiration_amplitude=tuple(v["respiration_amplitude"]),
        respiration_phase=tuple(v["respiration_phase"]), heart_frequency=v["heart_frequency"],
        heart_amplitude=tuple(v["heart_amplitude"]), heart_phase=tuple(v["heart_phase"]),
        heart_harmonics=tuple(v["heart_harmonics"]))
    if not any(v[name] for name in VARIABILITY):
        return base  # the metronome: the paper's motion, bit for bit
    heart = v["heart_frequency"] and Rhythm(1.0 / v["heart_frequency"], v["heart_rate_variability"], [v["seed"], 2],
                                            v["ectopic_beat_rate"])
    respiration = v["respiration_frequency"] and Rhythm(
        1.0 / v["respiration_frequency"], v["respiration_variability"], [v["seed"], 3],
        depth_variability=v["respiration_depth_variability"])
    return VariableMotion(base, heart, respiration)


def make_tissue(v: dict) -> TissueContact:
    model = tissue_models.make_model(v)
    tracker = Tracker(v["tracking_rate"], v["tracking_noise"], v["tracking_delay"], v["seed"])
    return TissueContact(model, make_motion(v), v["noise_amplitude"], v["seed"], tuple(v["sensor_dropout"]), tracker)


def tracker_exact(v: dict) -> bool:
    """Whether tissue_sim's tracker (values v) reports the true motion and its derivatives."""
    return Tracker(v["tracking_rate"], v["tracking_noise"], v["tracking_delay"], 0).exact
