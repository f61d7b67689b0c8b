"""`octopus train` writes TensorBoard event files beside episodes.csv, read
back here with TensorBoard's own reader."""

import csv
import shutil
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


def test_a_resumed_run_shows_each_episode_once(octopus, tmp_path):
    """A run resumed from an earlier checkpoint trains again the episodes
    after it: TensorBoard shows the new ones, not both."""
    config = tmp_path / "one-day.toml"
    config.write_text('[training]\nperiods = ["1/9-1/9"]\ncheckpoint_every = 1\nkeep_checkpoints = true\n')
    out = tmp_path / "run"
    train = [str(octopus), "train", "--agent", "bdq", "--quiet", "--config", str(config), "--episodes", "2"]
    subprocess.run([*train, "--out", str(out)], check=True, cwd=ROOT, capture_output=True)
    # As a run cut short after episode 1's events but before its checkpoint:
    # the checkpoint goes back to the snapshot after episode 0.
    shutil.rmtree(out / "checkpoint")
    shutil.copytree(out / "snapshots" / "episode-0001", out / "checkpoint")
    subprocess.run([*train, "--resume", str(out)], check=True, cwd=ROOT, capture_output=True)
    assert len(list(out.glob("events.out.tfevents.*"))) == 2, "the resumed run writes a file of its own"
    events = EventAccumulator(str(out))
    events.Reload()
    with open(out / "episodes.csv") as rows:
        episodes = list(csv.DictReader(rows))
    rewards = events.Scalars("episode/reward")
    assert [r.step for r in rewards] == [0, 1]
    assert rewards[1].value == pytest.approx(float(episodes[1]["total_reward"]), rel=1e-6), "the resumed episode's"
