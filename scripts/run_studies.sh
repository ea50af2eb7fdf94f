#!/usr/bin/env bash
# The paper's section 5 studies as recorded lockstep runs (escvs-sweep), for the figures of docs/studies/delay_noise.md.
# Usage: bash scripts/run_studies.sh OUT_DIR [DURATION_S]
set -euo pipefail
out=${1:?usage: run_studies.sh OUT_DIR [DURATION_S]}
dur=${2:-60}
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-23}
bin=$(dirname "$0")/../.venv/bin
sweep() { "$bin/escvs-sweep" "$@" --duration "$dur" --no-case-plots --domain-base "$ROS_DOMAIN_ID"; }
sweep config/quad.yaml      --delay 0,0.01,0.02,0.05 --out "$out/quadcopter_delay"
sweep config/quad.yaml      --noise-std 0.005,0.01,0.02 --out "$out/quadcopter_noise"
sweep config/satellite.yaml --delay 0,0.01,0.02,0.05 --out "$out/satellite_delay"
sweep config/satellite.yaml --noise-std 0.02,0.05,0.1 --out "$out/satellite_noise"
sweep config/unicycle.yaml  --delay 0,0.01,0.02,0.05 --out "$out/unicycle_delay"
sweep config/unicycle.yaml  --noise-std 0.05,0.1,0.2 --out "$out/unicycle_noise"
