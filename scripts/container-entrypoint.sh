#!/usr/bin/env bash
# The image's entrypoint: octopus with the arguments given, and one rule for
# training runs in containers that stop and start again. `train ... --out
# DIR` continues DIR with `--resume DIR` once DIR holds a checkpoint, so a
# compose service that is stopped and started, or a task that Swarm
# restarts after a failure, goes on from its last checkpoint (the episodes
# after it are dropped from episodes.csv and run again: none lost, none
# doubled) instead of refusing a folder that exists.
set -euo pipefail
octopus="${OCTOPUS_BIN:-/octopus/bin/octopus}"
if [ "${1:-}" = train ]; then
  out=""
  previous=""
  for arg in "$@"; do
    case "$arg" in
      --out=*) out=${arg#--out=} ;;
      *) [ "$previous" = --out ] && out=$arg ;;
    esac
    previous=$arg
  done
  if [ -n "$out" ] && [ -f "$out/checkpoint/state.json" ]; then
    args=()
    previous=""
    for arg in "$@"; do
      case "$arg" in
        --out) ;;
        --out=*) args+=("--resume" "${arg#--out=}") ;;
        *) if [ "$previous" = --out ]; then args+=("--resume" "$arg"); else args+=("$arg"); fi ;;
      esac
      previous=$arg
    done
    echo "octopus-container: $out has a checkpoint; resuming it" >&2
    exec "$octopus" "${args[@]}"
  fi
fi
exec "$octopus" "$@"
