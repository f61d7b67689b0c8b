#!/usr/bin/env bash
# Sets up what is missing (venv, EnergyPlus), then runs every test of the
# workspace, those against the real EnergyPlus included: they fail, never
# skip, when EnergyPlus cannot be found.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
scripts/setup.sh
cargo test --workspace --locked "$@"
