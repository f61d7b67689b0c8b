"""The environment as Gymnasium sees it: registration, declared spaces, and
Gymnasium's own environment checker on both action spaces."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import octopus_gym
from octopus_gym import OctopusEnv

ONE_DAY = "1/9-1/9"


@pytest.mark.parametrize("action_space", ["discrete", "continuous"])
def test_gymnasium_env_checker_passes(action_space):
    env = OctopusEnv(period=ONE_DAY, action_space=action_space)
    try:
        check_env(env, skip_render_check=True)
    finally:
        env.close()


def test_a_bundled_model_is_chosen_by_name_and_an_unknown_one_is_named_with_those_it_knows():
    env = OctopusEnv(model="test_zone", period=ONE_DAY)
    try:
        assert env.action_names == ["heating_setpoint", "cooling_setpoint"]
        observation, _ = env.reset()
        assert observation.shape == env.observation_space.shape
    finally:
        env.close()
    with pytest.raises(octopus_gym.OctopusError, match=r"no bundled model of that name \(bundled: .*test_zone"):
        OctopusEnv(model="tset_zone")


# The bundled models whose mappings read several zones.
MULTI_ZONE = {"doe_small_office", "doe_medium_office", "doe_midrise_apartment", "five_zone", "radiant_house"}


@pytest.mark.parametrize("model", octopus_gym.bundled_models(), ids=lambda model: model["gym_id"])
def test_every_bundled_model_is_a_gymnasium_id_that_runs_a_winter_day_of_random_actions(model):
    env = gymnasium.make(model["gym_id"], period=ONE_DAY)
    try:
        assert env.unwrapped.action_names == model["actuated"]
        env.reset(seed=0)
        env.action_space.seed(0)
        steps, truncated = 0, False
        while not truncated:
            _, _, terminated, truncated, info = env.step(env.action_space.sample())
            steps += 1
            assert not terminated
        # A day of the model's zone time steps.
        assert steps == info["episode"]["steps"] == 24 * model["steps_per_hour"], info["episode"]
        assert info["episode"]["energy_kwh"] > 0, info["episode"]
        # A multi-zone mapping's zones, each with its discomfort; the run's
        # is their mean, as BOPTEST's.
        zones = info["episode"].get("zones", [])
        assert (len(zones) > 1) == (model["name"] in MULTI_ZONE), (model["name"], zones)
        if zones:
            read = [zone["tdis_kh"] for zone in zones if zone["tdis_kh"] is not None]
            assert info["episode"]["kpis"]["tdis_kh"] == pytest.approx(sum(read) / len(read), abs=1e-9)
    finally:
        env.close()


def test_the_office_declares_the_papers_spaces_by_role_name():
    env = gymnasium.make("octopus/Office-v0", period=ONE_DAY)
    try:
        office = env.unwrapped
        assert isinstance(office, OctopusEnv)
        assert office.action_names == ["heating_setpoint", "cooling_setpoint", "dimming", "slat_angle", "window_opening"]
        assert office.branch_names == ["hvac", "lighting", "blind", "window"]
        assert list(env.action_space.nvec) == [66, 33, 33, 33]
        assert len(office.state_names) == 15 and office.state_names[0] == "outdoor_temperature"
        assert env.observation_space.dtype == np.float32
        assert env.observation_space.low[0] == -30.0 and env.observation_space.high[0] == 50.0
    finally:
        env.close()


def test_a_continuous_space_is_in_physical_units_and_levels_shape_the_discrete_one():
    continuous = OctopusEnv(period=ONE_DAY, action_space="continuous")
    discrete = OctopusEnv(period=ONE_DAY, levels=[33, 9, 9, 5], history=1, normalized_observation=True)
    try:
        assert list(continuous.action_space.low) == [10.0, 12.0, 0.0, 1.0, 0.0]
        assert list(continuous.action_space.high) == [32.0, 35.0, 1.0, 180.0, 1.0]
        assert list(discrete.action_space.nvec) == [33, 9, 9, 5]
        assert discrete.observation_space.shape == (30,)
        assert discrete.state_names[15] == "outdoor_temperature@-1"
        assert np.all(discrete.observation_space.low == 0.0) and np.all(discrete.observation_space.high == 1.0)
    finally:
        continuous.close()
        discrete.close()


def test_a_step_reports_the_reward_terms_energy_comfort_and_the_simulated_time():
    env = OctopusEnv(period=ONE_DAY)
    try:
        observation, info = env.reset(seed=1)
        assert info == {"time": 0.0, "date": "2017-01-09T00:00:00"}
        assert observation in env.observation_space
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert (terminated, truncated) == (False, False)
        assert info["date"] == "2017-01-09T00:15:00" and info["time"] == 900.0
        assert set(info["reward_terms"]) == {"energy_kwh", "thermal", "visual", "air"}
        assert info["energy_kwh"] == pytest.approx(info["hvac_kwh"] + info["lights_kwh"])
        for key in ("pmv", "illuminance", "co2"):
            assert isinstance(info[key], float)
        assert info["occupied"] is False, "nobody is in the office at a quarter past midnight"
        assert reward < 0.0
    finally:
        env.close()


def test_the_last_step_truncates_with_the_episodes_summary_in_run_json_keys(octopus):
    from conftest import run_json

    cli = run_json(octopus, "run", "--period", ONE_DAY)
    env = OctopusEnv(period=ONE_DAY)
    try:
        env.reset(seed=0)
        steps = 0
        while True:
            _, _, terminated, truncated, info = env.step(env.action_space.sample())
            steps += 1
            assert terminated is False
            if truncated:
                break
        assert steps == 96
        assert info["date"] == "2017-01-10T00:00:00"
        assert set(info["episode"]) == set(cli), "the same keys as run --json"
        assert info["episode"]["steps"] == 96
    finally:
        env.close()


def test_the_native_module_links_no_libtorch_and_no_libpython():
    import subprocess

    from octopus_gym import _core

    linked = subprocess.run(["ldd", _core.__file__], check=True, capture_output=True, text=True).stdout
    assert "torch" not in linked and "c10" not in linked, linked
    assert "libpython" not in linked, "an extension module takes Python's symbols from the interpreter"


def test_the_rules_names_come_from_the_core_and_read_a_checkpoints_rules():
    import json

    import octopus_gym
    from octopus_gym import checkpoint_settings

    from conftest import ROOT

    names = octopus_gym.rule_names()
    assert "window.lockout_c" in names and "lights_shutoff" in names and len(names) == 7, names
    # The shipped agent's state, written before the rules were one value, names them flat.
    agent = ROOT / "energyplus_models" / "octopus_office" / "agents" / "chicago" / "bdq"
    state = json.loads((agent / "state.json").read_text())
    assert "rules" not in state and state["window_lockout_c"] == 15.0
    rules = checkpoint_settings(agent)["rules"]
    assert rules == {
        "lights_shutoff": True,
        "window": {"lockout_c": 15.0, "contact_heating_c": 15.0},
        "heating_setback_c": 16.67,
        "daylight_floor_lux": 530.0,
    }
