#!/usr/bin/env bash
# Local stand-ins for the Dockerfile's two bases, for a machine that cannot
# pull from the public image registry but reaches Debian's packages:
#
#   octopus-base/runtime:bookworm  Debian bookworm (minbase), for RUNTIME
#   octopus-base/builder:bookworm  the same with a C toolchain, Python and
#                                  this machine's Rust toolchain, for BUILDER
#
# Both carry this machine's CA certificates, so that a build behind an
# intercepting proxy reaches crates.io and PyPI (with `--network host`).
# Build with them:
#   docker build --network host \
#     --build-arg BUILDER=octopus-base/builder:bookworm \
#     --build-arg RUNTIME=octopus-base/runtime:bookworm -t octopus .
# Needs root (debootstrap, docker). Safe to run again: an image that exists
# is kept (FORCE=1 makes them anew).
set -euo pipefail
if [ "$(id -u)" != 0 ]; then
  echo "docker-base: debootstrap needs root; run it with sudo" >&2
  exit 1
fi
suite=bookworm
mirror="${DEBIAN_MIRROR:-http://deb.debian.org/debian}"
toolchain="${RUST_TOOLCHAIN:-$(rustc --print sysroot 2>/dev/null || true)}"
work="$(mktemp -d /tmp/octopus-base.XXXXXX)"
trap 'rm -rf "$work"' EXIT

have() { docker image inspect "$1" > /dev/null 2>&1 && [ -z "${FORCE:-}" ]; }

# root DIR INCLUDES: a minbase bookworm in DIR with those packages, this
# machine's CA bundle, and apt's lists cleared.
root() {
  local dir=$1 include=$2
  debootstrap --variant=minbase ${include:+--include="$include"} "$suite" "$dir" "$mirror" > "$work/debootstrap.log" 2>&1 \
    || { tail -20 "$work/debootstrap.log" >&2; exit 1; }
  if [ -f /etc/ssl/certs/ca-certificates.crt ]; then
    mkdir -p "$dir/etc/ssl/certs"
    cp /etc/ssl/certs/ca-certificates.crt "$dir/etc/ssl/certs/ca-certificates.crt"
  fi
  rm -rf "$dir"/var/lib/apt/lists/* "$dir"/var/cache/apt/*.bin "$dir"/usr/share/doc/* "$dir"/usr/share/man/*
}

if have octopus-base/runtime:$suite; then
  echo "docker-base: octopus-base/runtime:$suite exists"
else
  started=$(date +%s)
  root "$work/runtime" ca-certificates
  tar -C "$work/runtime" -c . | docker import - octopus-base/runtime:$suite > /dev/null
  echo "docker-base: octopus-base/runtime:$suite made in $(( $(date +%s) - started )) s"
fi

if have octopus-base/builder:$suite; then
  echo "docker-base: octopus-base/builder:$suite exists"
else
  if [ -z "$toolchain" ] || [ ! -x "$toolchain/bin/cargo" ]; then
    echo "docker-base: no Rust toolchain with cargo found (rustc --print sysroot; set RUST_TOOLCHAIN)" >&2
    exit 1
  fi
  started=$(date +%s)
  root "$work/builder" ca-certificates,build-essential,git,python3,python3-venv,python3-pip,pkg-config
  mkdir -p "$work/builder/usr/local/rust" "$work/builder/usr/local/cargo"
  cp -a "$toolchain/bin" "$toolchain/lib" "$work/builder/usr/local/rust/"
  # As the official rust image has them: cargo and rustc on PATH, CARGO_HOME
  # beside them.
  tar -C "$work/builder" -c . | docker import \
    --change 'ENV PATH=/usr/local/rust/bin:/usr/local/cargo/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
    --change 'ENV CARGO_HOME=/usr/local/cargo' \
    - octopus-base/builder:$suite > /dev/null
  echo "docker-base: octopus-base/builder:$suite made in $(( $(date +%s) - started )) s (Rust from $toolchain)"
fi
