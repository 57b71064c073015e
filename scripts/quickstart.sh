#!/usr/bin/env bash
# Installs sasc and runs the main job: a small default study (20 participants x 3 trials
# per env per paradigm), imitation learning (train pi_il per environment on its
# successful shared-control demonstrations, evaluate pi_il and pi_il-sc), and the
# report with its imitation section; prints where report.md is.
# Extra arguments go to `sasc study run` (e.g. `--trials 10` for the paper's full
# protocol, which takes several times longer; `--out DIR` for another directory).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/sasc/target}"
python3 -m pip install -q --upgrade "maturin>=1.7,<2" 2>&1 | grep -v "Running pip as the 'root' user" || true
python3 -m pip install -q -e ".[il]" 2>&1 | grep -v "Running pip as the 'root' user" || true
sasc study run --out runs/quickstart --participants 20 --trials 3 --with-il "$@"
