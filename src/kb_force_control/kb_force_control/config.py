"""Parameters of the force-control nodes (names, defaults, units, ranges) and builders.

Shared by the ROS nodes and the in-process engine. Defaults: the paper's scenario with the
departures documented in docs/DEPARTURES.md (k = 0.5, fast Kalman filter, reference regressor).
"""
from __future__ import annotations

import math

from d2m2_description.model import load_model
from kb_common.loop_params import CONTROL_RATE, FRAME_ID, REALTIME, RUN_ID
from kb_common.realtime import PROCESS_PARAMS
from kb_common.spec import Param
from kb_force_control.cartesian import CartesianController, TrackingGains
from kb_force_control.kb_adaptive import REGRESSORS
from kb_force_control.kalman import SENSOR_RANGE, ForceFilter
from kb_force_control.oscillation_guard import GuardSettings, OscillationGuard
from kb_force_control.laws import LAW_PARAMS, check_laws, make_law
from kb_force_control.reference import PROFILES, ForceReference, StepsReference, random_reference
from kb_force_control.tissue_estimator import ESTIMATOR_PARAMS, HarmonicMotionEstimator, estimator_settings
from kb_force_control.tissue_filter import MAX_OMEGA_DT, MODES, SampledMotionFilter, TissueMotionFilter
from kb_force_control.safety import SafetyLimits, SafetySupervisor

TISSUE_FILTER_HZ = 10.0  # Hz, the tissue filter's bandwidth kb_run gives a controller behind an inexact tracker

AUTOSTART = Param("autostart", True, "configure and activate this managed node at start (kb_run: false, it "
                  "drives the lifecycle itself)", read_only=True)

FILTER_PARAMS = (
    CONTROL_RATE,
    FRAME_ID,
    RUN_ID,
    REALTIME,
    AUTOSTART,
    *PROCESS_PARAMS,
    Param("jerk_density", 1.0e8, "Kalman process noise: spectral density of the force jerk, N²/s⁵", 1e-6, 1e20),
    Param("measurement_std", 0.01 / math.sqrt(3.0), "Kalman measurement noise standard deviation, N", 1e-9, 100.0),
    Param("max_coast", 5, "rejected readings in a row the filter predicts over before it stops the run", 0, 1000,
          read_only=True),
    Param("sensor_range", SENSOR_RANGE, "the force sensor's measuring range, N per axis: a reading beyond it is "
          "rejected (coasted over) before it enters the filter", 1e-3, 1e6, read_only=True),
)

FORCE_LIMIT = Param("force_limit", 8.0, "contact force above which the controller latches the safe stop, N "
                    "(force_reference: the bound of Fd, which stays FD_MARGIN below it); only lowered live",
                    0.1, 100.0, lower_only=True)
FD_MARGIN = 1.0  # N: Fd's peak stays this far below force_limit (the fixed run's peak error is 0.52 N: README)

REFERENCE_PARAMS = (
    FRAME_ID,
    RUN_ID,
    REALTIME,
    *PROCESS_PARAMS,
    FORCE_LIMIT,
    Param("profile", PROFILES[0], "Fd(t): 'multisine' (eq. 26: offset, amplitudes, frequencies, phases), 'steps' "
          "(steps.*), 'random' (random.*)", choices=PROFILES),
    Param("offset", 3.0, "constant part of Fd, N (eq. 26)", -100.0, 100.0),
    Param("amplitudes", [1.2, 0.5, 0.8], "amplitude of each sinusoid of Fd, N (eq. 26)", -100.0, 100.0),
    Param("frequencies", [1.5, 1.0, 2.0], "angular frequency of each sinusoid, rad/s (eq. 26)", 0.0, 1000.0),
    Param("phases", [0.0, 0.0, 0.0], "phase of each sinusoid, rad", -7.0, 7.0),
    Param("steps.levels", [2.0, 4.0, 3.0], "steps profile: the levels Fd holds in turn, cycling, N", -100.0, 100.0),
    Param("steps.hold", 3.0, "steps profile: how long each level is held, s", 1e-3, 1e4),
    Param("steps.edge", 0.5, "steps profile: duration of the smoothed (quintic) edge between levels, s", 1e-3, 1e4),
    Param("random.bounds", [1.5, 4.5], "random profile: Fd stays within [lo, hi], N", -100.0, 100.0),
    Param("random.bandwidth", 2.0, "random profile: the highest angular frequency in Fd, rad/s", 1e-3, 1000.0),
    Param("random.components", 8, "random profile: number of sinusoids (random frequency and phase)", 1, 1000),
    Param("random.seed", 1, "random profile: seed of the frequencies, phases and amplitudes", 0, 2**31 - 1),
)

CONTROLLER_PARAMS = (
    CONTROL_RATE,
    FRAME_ID,
    RUN_ID,
    REALTIME,
    AUTOSTART,
    *PROCESS_PARAMS,
    Param("k", 0.5, "gain on the sliding variable s in u (eq. 14), s", 0.0, 100.0),
    Param("a", 0.5, "force-error gain in Ḟs = Ḟd − a·ΔF (eq. 11), 1/s", 0.0, 1000.0),
    Param("L1", 0.2, "adaptation gain of θ̂1 (eq. 15); 0 with L2, L3: fixed parameters", 0.0, 1e6),
    Param("L2", 0.2, "adaptation gain of θ̂2 (eq. 16)", 0.0, 1e6),
    Param("L3", 1.5, "adaptation gain of θ̂3 (eq. 17)", 0.0, 1e6),
    Param("theta_hat_0", [0.04, 0.5, 50.0], "initial estimates θ̂1 = α/β (m/N), θ̂2 = 1/β (m/(N·s)), θ̂3 = γ/β (1/s) (eq. 9)", -1e6, 1e6,
          read_only=True),
    Param("regressor", "reference", "adaptation regressor: 'reference' uses F̈d, Ḟd (desired compensation), "
          "'sliding' uses F̈s, Ḟs as printed in eq. 15-16", choices=REGRESSORS),
    Param("tracking_kp", 400.0, "stiffness of tissue-point tracking on X, Y, 1/s²", 0.0, 1e6),
    Param("tracking_kd", 40.0, "damping of tissue-point tracking on X, Y, 1/s", 0.0, 1e4),
    Param("axis_kp", 400.0, "stiffness of keeping the tool axis down, 1/s²", 0.0, 1e6),
    Param("axis_kd", 40.0, "damping of keeping the tool axis down, 1/s", 0.0, 1e4),
    # safety limits: read-only, or only lowered live (spec.Param.lower_only): never loosened while running
    Param("stale_periods", 5, "real time: inputs older than this many periods latch the safe stop", 1, 10000,
          lower_only=True),
    Param("tracker_timeout", 0.25, "real time: a tissue tracker sample older than this (by its capture stamp) "
          "latches the safe stop, s", 1e-4, 100.0, lower_only=True),
    FORCE_LIMIT,
    Param("release_force", 0.5, "the safe stop retracts until the force is below this, then holds, N", 0.0, 100.0,
          read_only=True),
    Param("retract_speed", 0.05, "retract speed of the safe stop along the contact normal, m/s", 0.0, 1.0,
          read_only=True),
    Param("clearance", 0.02, "after the release, the safe stop retreats this much further, then holds, m", 0.0, 0.5,
          read_only=True),
    Param("u_limit", 50.0, "saturation of each task acceleration, m/s² (rad/s² for the tool axis); only lowered "
          "live", 0.1, 1e4, lower_only=True),
    Param("wrench_limit", 60.0, "saturation of the actuated force Fa (norm), N; only lowered live", 0.1, 1e4,
          lower_only=True),
    Param("theta_min", [-1.0, -1.0, -100.0], "projection box of θ̂: lower bounds (θ̂1, θ̂2, θ̂3)", -1e6, 1e6),
    Param("theta_max", [1.0, 10.0, 200.0], "projection box of θ̂: upper bounds (θ̂1, θ̂2, θ̂3)", -1e6, 1e6),
    Param("tissue_filter_bandwidth", 0.0, "bandwidth of the controller's own estimate of the tissue velocity and "
          "acceleration from the tracked position, Hz; 0: the tracker's own (exact tracker; kb_run sets "
          f"{TISSUE_FILTER_HZ:g} Hz when tissue_sim's tracker is not exact)", 0.0, 1000.0, read_only=True),
    Param("tissue_filter_mode", MODES[0], "the tissue filter: 'continuous', an observer fed the held position "
          "every period; 'sampled', a fading-memory filter that predicts every period and corrects at each new "
          "tracker sample (tissue_filter.py); 'harmonic', an EKF of respiration and heartbeat as Fourier series "
          "with online frequencies, each sample fused at its capture time (tissue_estimator.py; bandwidth 0: "
          "pass-through, else on)", choices=MODES, read_only=True),
    *ESTIMATOR_PARAMS,
    Param("model_mass_scale", 1.0, "mass scale of the controller's model vs the robot (calibration error)",
          0.1, 10.0, read_only=True),
    *LAW_PARAMS,
    # the oscillation guard is a safety function: none of its settings changes live
    Param("guard_enabled", True, "oscillation guard: lower the gain, then stop, on a growing force oscillation",
          read_only=True),
    Param("guard_window", 0.01, "oscillation guard: window of the energy of the command's second difference, s",
          1e-4, 10.0, read_only=True),
    Param("guard_threshold", 8.0, "oscillation guard: rms of the second difference of the law's u that counts "
          "as an oscillation, m/s²", 1e-6, 1e6, read_only=True),
    Param("guard_factor", 0.5, "oscillation guard: the gain's multiplier at each step", 0.01, 0.99, read_only=True),
    Param("guard_steps", 4, "oscillation guard: gain steps before the safe stop", 0, 100, read_only=True),
    Param("guard_hold", 0.05, "oscillation guard: time after a step before the next judgement, s", 0.0, 100.0,
          read_only=True),
)


def check_controller(v: dict) -> str | None:
    for name in ("theta_hat_0", "theta_min", "theta_max"):
        if len(v[name]) != 3:
            return f"{name} must have 3 values (θ̂1, θ̂2, θ̂3)"
    if not all(lo < hi for lo, hi in zip(v["theta_min"], v["theta_max"])):
        return "theta_min must be below theta_max, element by element"
    if not v["release_force"] < v["force_limit"]:
        return "release_force must be below force_limit"
    if v["tissue_filter_mode"] == "continuous" and \
            2 * math.pi * v["tissue_filter_bandwidth"] / v["control_rate"] > MAX_OMEGA_DT:
        return (f"tissue_filter_bandwidth must be at most {MAX_OMEGA_DT:g}·control_rate/(2π) = "
                f"{MAX_OMEGA_DT * v['control_rate'] / (2 * math.pi):.4g} Hz (the continuous mode's forward-Euler "
                "observer; the sampled mode has no such bound)")
    if len(v["estimator_frequencies"]) != 2:
        return "estimator_frequencies must be [respiration, heart] in Hz"
    return check_laws(v)


def check_reference(v: dict) -> str | None:
    if not len(v["amplitudes"]) == len(v["frequencies"]) == len(v["phases"]):
        return "amplitudes, frequencies and phases must have the same length"
    if not v["steps.levels"]:
        return "steps.levels must have at least one level"
    lo_hi = v["random.bounds"]
    if len(lo_hi) != 2 or not lo_hi[0] < lo_hi[1]:
        return "random.bounds must be [lo, hi] with lo < hi, N"
    peak, how = reference_peak(v)
    if peak > v["force_limit"] - FD_MARGIN:
        return (f"Fd could reach {how} = {peak:g} N, above force_limit {v['force_limit']:g} N "
                f"minus the margin {FD_MARGIN:g} N: the reference would drive the tool into the safe stop")
    return None


def reference_peak(v: dict) -> tuple[float, str]:
    """The largest Fd the profile can give, N, and how it is reached."""
    if v["profile"] == "steps":
        return max(v["steps.levels"]), "max(steps.levels)"
    if v["profile"] == "random":
        return v["random.bounds"][1], "the upper random.bounds"
    return v["offset"] + sum(abs(a) for a in v["amplitudes"]), "offset + sum(|amplitudes|)"  # eq. 26


def check_reference_limit(reference: dict, controller: dict) -> str | None:
    """Across nodes (kb_suite.scenario): the reference's bound is the controller's force limit, or stricter."""
    if reference["force_limit"] > controller["force_limit"]:
        return (f"force_reference.force_limit {reference['force_limit']:g} N is above the controller's "
                f"force_limit {controller['force_limit']:g} N")
    return None


def make_filter(v: dict) -> ForceFilter:
    return ForceFilter(1.0 / v["control_rate"], v["jerk_density"], v["measurement_std"], v["max_coast"],
                       v["sensor_range"])


def make_reference(v: dict):
    """The profile v["profile"] names: sample(t) -> (Fd, Ḟd, F̈d)."""
    if v["profile"] == "steps":
        return StepsReference(tuple(v["steps.levels"]), v["steps.hold"], v["steps.edge"])
    if v["profile"] == "random":
        return random_reference(tuple(v["random.bounds"]), v["random.bandwidth"], v["random.components"],
                                v["random.seed"])
    return ForceReference(v["offset"], tuple(v["amplitudes"]), tuple(v["frequencies"]), tuple(v["phases"]))


def safety_limits(v: dict) -> SafetyLimits:
    return SafetyLimits(v["force_limit"], v["release_force"], v["retract_speed"], v["u_limit"], v["wrench_limit"],
                        v["clearance"])


def tracking_gains(v: dict) -> TrackingGains:
    return TrackingGains(v["tracking_kp"], v["tracking_kd"], v["axis_kp"], v["axis_kd"])


def guard_settings(v: dict) -> GuardSettings:
    return GuardSettings(v["guard_enabled"], v["guard_window"], v["guard_threshold"], v["guard_factor"],
                         v["guard_steps"], v["guard_hold"])


def make_controller(v: dict) -> CartesianController:
    return CartesianController(load_model(mass_scale=v["model_mass_scale"]), make_law(v), tracking_gains(v),
                               SafetySupervisor(safety_limits(v)), OscillationGuard(guard_settings(v)))


def make_tissue_filter(v: dict):
    """The tissue_filter_mode's filter: update(p, v, a, captured, now) -> (x̂t, ẋt, ẍt)."""
    if v["tissue_filter_mode"] == "harmonic":
        return HarmonicMotionEstimator(estimator_settings(v), v["tissue_filter_bandwidth"])
    kind = SampledMotionFilter if v["tissue_filter_mode"] == "sampled" else TissueMotionFilter
    return kind(v["tissue_filter_bandwidth"], 1.0 / v["control_rate"])
