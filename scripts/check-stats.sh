#!/usr/bin/env bash
# The main table's statistics over seeds computed by rliable, into
# results/data/rliable.csv, for the report's own estimators to be checked
# against (the results tests compare them). Needs PyPI once, for a venv of
# its own under runs/ (rliable pins numpy and scipy that the project's venv
# need not share).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
venv="${RLIABLE_VENV:-runs/rliable-venv}"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  # arch 7.2, which rliable 1.2 imports, does not load under pandas 3.
  "$venv/bin/pip" install --quiet --disable-pip-version-check "rliable==1.2.0" "arch==7.2.0" "pandas<3"
fi
"$venv/bin/python" scripts/check-stats.py "$@"
