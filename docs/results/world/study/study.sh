#!/bin/sh
# The reduced study: 4 trackers x 5 tissue models x 2 tissue filters (exact: one), 0.1 mm noise, no HRV, 20 s runs.
cd "$(git rev-parse --show-toplevel)"
M="--param tissue_sim.model kelvin_boltzmann kelvin_voigt maxwell hunt_crossley elastic"
COMMON="--duration 20 --window 10 --end-at-safe-stop --jobs 2 --quiet --engine inprocess"
F="--param adaptive_force_controller.tissue_filter_mode continuous harmonic"
date -u > docs/results/world/study/study.log
.venv/bin/kb_sweep $M $COMMON > docs/results/world/study/study_exact.csv 2>> docs/results/world/study/study.log
for T in "250.0 0.004" "60.0 0.02" "30.0 0.04"; do
  set -- $T
  .venv/bin/kb_sweep $M $F --param tissue_sim.tracking_rate $1 --param tissue_sim.tracking_delay $2 --param tissue_sim.tracking_noise 0.0001 $COMMON > docs/results/world/study/study_$1.csv 2>> docs/results/world/study/study.log
done
date -u >> docs/results/world/study/study.log
