# docs/results/world.md's camera run: config/paper.yaml as of 2026-12-20 behind a 30 Hz camera,
# 40 ms late, 0.1 mm noise, with the harmonic tissue-motion estimator (its latency given for the
# lock-step nodes).
# The paper's simulation scenario (Liu, Moreira, Poignet 2012, section V), run at 1 kHz.
# Eq. 26 reference, eq. 27 tissue, θ̂(0) = (0.04, 0.5, 50), ±0.01 N sensor noise, 45 s,
# with the departures that make a 1 kHz discrete loop with a filtered Ḟe work
# (docs/DEPARTURES.md): k = 0.5 instead of 3, a fast Kalman filter, the reference regressor.
# Its law is the stability-aware kb_identified (docs/CONTROL.md: α, β, γ identified online, k
# scheduled so that the force-rate pole (θ̂2 + k)/θ̂1 is 150 rad/s), what a run without --controller
# runs. The paper's laws use the same k, a, L and θ̂(0): kb_run --controller fixed (law kb_fixed,
# the fixed-parameter run, Fig. 6) and --controller adaptive (law kb_adaptive, eq. 10-17, Fig. 7),
# the two runs of make demo.
/**:
  ros__parameters:
    control_rate: 1000.0
    frame_id: world

d2m2_plant:
  ros__parameters:
    substeps: 1
    initial_tip_position: [0.4, 0.0, 0.15]
    duration: 45.0
    command_timeout: 5.0

tissue_sim:
  ros__parameters:
    tracking_rate: 30.0
    tracking_delay: 0.04
    tracking_noise: 1.0e-4
    alpha: 0.0567
    beta: 30.705
    gamma: 100.65
    respiration_frequency: 0.25
    respiration_amplitude: [0.003, 0.001, 0.003]
    respiration_phase: [0.0, 1.0, 0.5]
    heart_frequency: 1.2
    heart_amplitude: [0.002, 0.0007, 0.002]
    heart_phase: [0.0, 0.6, 0.3]
    heart_harmonics: [1.0, 0.4, 0.2]
    noise_amplitude: 0.01
    seed: 1

force_filter:
  ros__parameters:
    jerk_density: 1.0e+8
    measurement_std: 0.005773502691896258

force_reference:
  ros__parameters:
    offset: 3.0
    amplitudes: [1.2, 0.5, 0.8]
    frequencies: [1.5, 1.0, 2.0]
    phases: [0.0, 0.0, 0.0]

adaptive_force_controller:
  ros__parameters:
    tissue_filter_mode: harmonic
    estimator_latency: 0.04
    k: 0.5
    a: 0.5
    L1: 0.2
    L2: 0.2
    L3: 1.5
    theta_hat_0: [0.04, 0.5, 50.0]
    regressor: reference
    law: kb_identified
    tracking_kp: 400.0
    tracking_kd: 40.0
    axis_kp: 400.0
    axis_kd: 40.0
