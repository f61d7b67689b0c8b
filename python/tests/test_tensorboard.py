"""`octopus train` writes TensorBoard event files beside episodes.csv, read
back here with TensorBoard's own reader."""

import csv
import subprocess

import pytest
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from conftest import ROOT

TAGS = {
    "episode/reward",
    "episode/energy_kwh",
    "episode/pmv_violation",
    "episode/illuminance_violation",
    "episode/co2_violation",
    "kpi/tdis_kh",
    "kpi/idis_ppmh",
    "kpi/ener_kwh_m2",
    "kpi/cost_per_m2",
    "kpi/emis_kg_m2",
    "kpi/pele_kw_m2",
    "kpi/time_rat",
    "train/loss",
    "train/sigma",
    "time/wall_s",
    "time/learner_s",
    "time/energyplus_s",
}


def test_train_writes_every_curve_as_a_tensorboard_scalar(octopus, tmp_path):
    config = tmp_path / "one-day.toml"
    # Two one-day episodes of 96 steps; the learner starts within the second,
    # so only it has a loss.
    config.write_text('[agent]\nlearning_starts = 120\n[training]\nperiods = ["1/9-1/9"]\n')
    out = tmp_path / "run"
    subprocess.run(
        [str(octopus), "train", "--agent", "bdq", "--episodes", "2", "--quiet", "--config", str(config), "--out", str(out)],
        check=True,
        cwd=ROOT,
        capture_output=True,
    )
    events = EventAccumulator(str(out))
    events.Reload()
    assert TAGS <= set(events.Tags()["scalars"]), sorted(TAGS - set(events.Tags()["scalars"]))
    with open(out / "episodes.csv") as rows:
        episodes = list(csv.DictReader(rows))
    rewards = events.Scalars("episode/reward")
    assert [r.step for r in rewards] == [0, 1]
    for scalar, row in zip(rewards, episodes):
        assert scalar.value == pytest.approx(float(row["total_reward"]), rel=1e-6)
    assert [s.step for s in events.Scalars("train/loss")] == [1], "no loss before the learner starts"
