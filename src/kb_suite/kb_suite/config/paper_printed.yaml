# The paper's printed numbers, unchanged: k = 3, a = 0.5, the update laws of eq. 15-17 with the
# regressor F̈s, Ḟs, at the suite's default 1 kHz with the Kalman-filtered force rate.
# What it does and why: docs/DEPARTURES.md. In short, the force-rate loop of eq. 14 has a pole
# near (1 + k·β)/α ≈ 1.6·10³ rad/s with k = 3, too fast for a 1 kHz loop closed through a
# causal filter of the noisy force; the run is unstable and ends in the controller's safe stop
# (force limit 8 N) within the first second. Try it: kb_run --scenario paper_printed --duration 2
/**:
  ros__parameters:
    control_rate: 1000.0
    frame_id: world

d2m2_plant:
  ros__parameters:
    duration: 45.0

adaptive_force_controller:
  ros__parameters:
    k: 3.0
    a: 0.5
    L1: 0.2
    L2: 0.2
    L3: 1.5
    theta_hat_0: [0.04, 0.5, 50.0]
    regressor: sliding
