#!/usr/bin/env bash
# Installs sasc with every extra and runs every check and test: the README's
# test command, and what CI runs. Safe to repeat; builds are cached.
set -euo pipefail
cd "$(dirname "$0")/.."
# A persistent target dir makes repeat runs (and CI's fresh clones) incremental.
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/sasc/target}"
python3 -m pip install -q --upgrade "maturin>=1.7,<2" 2>&1 | grep -v "Running pip as the 'root' user" || true
python3 -m pip install -q -e ".[all]" 2>&1 | grep -v "Running pip as the 'root' user" || true
python3 -c "import sasc._sasc" # fail early if the extension did not build

echo "== cargo fmt";    cargo fmt --all -- --check
echo "== cargo clippy"; cargo clippy --workspace --all-targets -- -D warnings
# One command per line: under `set -e` a failing command before `&&` does not stop the script.
echo "== ruff";         ruff check python tests benches examples
echo "== ruff format";  ruff format --check python tests benches examples
echo "== stubtest";     python3 -m mypy.stubtest sasc._sasc
echo "== mypy";         python3 -m mypy
echo "== cargo test";   cargo test -p sasc-core
echo "== pytest";       python3 -m pytest
