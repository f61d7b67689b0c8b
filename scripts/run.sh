#!/usr/bin/env bash
# Sets up what is missing (venv, EnergyPlus, release build), then runs
# `octopus run` on the bundled default building and weather. Arguments are
# passed on: scripts/run.sh --controller fixed --set heating_setpoint=20 --set cooling_setpoint=25
#
# Only what the run needs: EnergyPlus and the `octopus` binary with its
# EnergyPlus worker, which link no libtorch. A trained agent's commands need
# `octopus-agents`, which scripts/test.sh builds (or scripts/setup.sh, then
# cargo build --release -p octopus-agents).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
OCTOPUS_SETUP="${OCTOPUS_SETUP:-run}" scripts/setup.sh
cargo build --release --locked --quiet -p octopus -p octopus-cosim
exec target/release/octopus run "$@"
