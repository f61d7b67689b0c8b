"""Each example in python/examples, run on a short period."""

import sys

import pytest

from conftest import ROOT, run_json

sys.path.insert(0, str(ROOT / "python" / "examples"))
import ppo_discrete  # noqa: E402
import shipped_agent  # noqa: E402
import wrappers  # noqa: E402

TWO_DAYS = "1/9-1/10"


def test_ppo_trains_two_short_episodes_and_saves_a_model_that_acts(tmp_path):
    from stable_baselines3 import PPO

    out = tmp_path / "ppo-octopus.zip"
    ppo_discrete.train(period="1/9-1/9", episodes=2, out=str(out), tensorboard=str(tmp_path / "runs"))
    assert out.is_file()
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    curves = EventAccumulator(str(tmp_path / "runs" / "ppo_1"))
    curves.Reload()
    assert "time/fps" in curves.Tags()["scalars"], "SB3 logs its curves beside octopus train's"
    model = PPO.load(out, device="cpu")
    assert model.num_timesteps == 2 * 96
    action, _ = model.predict(model.observation_space.sample(), deterministic=True)
    assert action.shape == (4,)


@pytest.mark.parametrize("city", ["chicago", "merced"])
def test_a_shipped_agent_exported_to_torchscript_acts_through_the_env_as_octopus_eval(octopus, city):
    checkpoint = ROOT / "energyplus_models" / "octopus_office" / "agents" / city / "bdq"
    cli = run_json(octopus, "eval", "--checkpoint", str(checkpoint), "--weather", city, "--period", TWO_DAYS)
    episode = shipped_agent.run_episode(str(checkpoint), str(octopus), weather=city, period=TWO_DAYS)
    assert episode["steps"] == cli["steps"] == 192
    for key in ("energy_kwh", "hvac_kwh", "lights_kwh"):
        assert episode[key] == pytest.approx(cli[key], rel=1e-9, abs=0), key
    for measure in ("pmv", "illuminance", "co2"):
        assert episode[measure]["violation_rate"] == cli[measure]["violation_rate"], measure


def test_gymnasiums_normalisation_and_statistics_wrappers_run_an_episode():
    statistics = wrappers.run_episode("1/9-1/9")
    assert int(statistics["l"]) == 96
    assert float(statistics["r"]) != 0.0
