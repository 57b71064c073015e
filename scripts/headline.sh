#!/usr/bin/env bash
# Reruns every headline figure of the README on the reporting seeds (docs/evaluation.md):
# the study sweep with imitation, the safety benchmark on three seeds and its summary,
# and the decision latency. Resumable (each step skips what its output dir holds).
# Usage: bash scripts/headline.sh [OUT_DIR (default runs)]
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-runs}"
sasc study sweep --seeds 101 202 303 404 505 --out "$OUT/sweep" --with-il --no-progress
for s in 101 202 303; do
  sasc bench safety --out "$OUT/bench$s" --seed "$s" --no-progress
done
sasc bench summary "$OUT/bench101" "$OUT/bench202" "$OUT/bench303" --out "$OUT/bench-summary"
python3 benches/bench_control.py --part latency
