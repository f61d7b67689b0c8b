#!/usr/bin/env bash
# Sets up what is missing (venv, EnergyPlus, octopus_gym), then runs every
# test of the workspace, those against the real EnergyPlus included: they
# fail, never skip, when EnergyPlus cannot be found. Then the Python front's
# tests (python/tests), against the release `octopus` they compare with.
#
# One profile, release, for both: the tests' build is the binaries' build,
# so the workspace compiles once (the few invariants the code checks are
# `assert!`s, which hold in release too).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
scripts/setup.sh
cargo test --workspace --release --locked "$@"
cargo build --release --locked --quiet -p octopus -p octopus-agents -p octopus-cosim
.venv/bin/python -m pytest python/tests -q -p no:cacheprovider
