#!/usr/bin/env bash
# The 10-minute soak (sanm_bringup.orchestration.soak), its output into docs/results/soak_10min.txt.
set -eo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
python -m sanm_bringup.soak --duration 600 --layout processes --out docs/results/soak_10min.txt
