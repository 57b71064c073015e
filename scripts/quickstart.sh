#!/usr/bin/env bash
# Installs sasc and runs the main job: the default study, which writes a report.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/sasc/target}"
python3 -m pip install -q --upgrade "maturin>=1.7,<2" 2>&1 | grep -v "Running pip as the 'root' user" || true
python3 -m pip install -q -e ".[il]" 2>&1 | grep -v "Running pip as the 'root' user" || true
sasc study run --out runs/quickstart "$@"
