"""Ray RLlib's PPO over two env runners (python/examples/rllib_ppo.py), each
runner with its own EnergyPlus in its own folder."""

import math
import re
import subprocess
import sys

from conftest import ROOT


def test_rllib_ppo_trains_an_iteration_on_two_env_runners(tmp_path):
    out = tmp_path / "runners"
    done = subprocess.run(
        [sys.executable, str(ROOT / "python" / "examples" / "rllib_ppo.py"), "--iterations", "1", "--env-runners", "2",
         "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=280,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    found = re.search(r"iteration 1: episode_return_mean (\S+)", done.stdout)
    assert found, done.stdout
    assert math.isfinite(float(found.group(1))), "each runner finished its day's episode"
    assert sorted(p.name for p in out.iterdir()) == ["runner-1-0", "runner-2-0"], "one folder per runner"
