#!/usr/bin/env bash
# Sets up what is missing (venv, EnergyPlus, release build), then runs
# `octopus run` on the bundled default building and weather. Arguments are
# passed on: scripts/run.sh --controller fixed --set heating_setpoint=20 --set cooling_setpoint=25
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
scripts/setup.sh
cargo build --release --locked --quiet -p octopus -p octopus-agents -p octopus-cosim
exec target/release/octopus run "$@"
