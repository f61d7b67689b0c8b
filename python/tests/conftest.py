"""Shared fixtures: the checkout, the built `octopus` command, and a check for
EnergyPlus processes left behind."""

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
OCTOPUS = Path(os.environ.get("OCTOPUS_BIN", ROOT / "target" / "release" / "octopus"))


@pytest.fixture(scope="session")
def octopus() -> Path:
    """The `octopus` binary that scripts/test.sh builds (release) before these tests."""
    assert OCTOPUS.is_file(), f"{OCTOPUS} is missing: scripts/test.sh builds it (cargo build --release -p octopus)"
    return OCTOPUS


def run_json(octopus: Path, *args: str) -> dict:
    """An `octopus` command's last line of output, as JSON."""
    done = subprocess.run([str(octopus), *args, "--json"], check=True, capture_output=True, text=True, cwd=ROOT)
    return json.loads(done.stdout.strip().splitlines()[-1])


def energyplus_processes(under: str) -> list[str]:
    """Live (not zombie) EnergyPlus processes whose command line names `under`."""
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            command = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            state = (proc / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if "energyplus" in command and under in command and state not in ("Z", "X"):
            found.append(f"{proc.name}: {command.strip()}")
    return found
