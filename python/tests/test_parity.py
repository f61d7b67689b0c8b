"""The environment runs the same core as `octopus run`: the same actions give
the same building, step for step."""

import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, run_json
from octopus_gym import OctopusEnv

sys.path.insert(0, str(ROOT / "python" / "examples"))
import rule_based  # noqa: E402

TWO_DAYS = "1/9-1/10"
# The rule-based baseline's occupied setpoints (70 and 74 °F), full lights,
# blind closed, window shut.
CONSTANT = {
    "heating_setpoint": rule_based.celsius(70.0),
    "cooling_setpoint": rule_based.celsius(74.0),
    "dimming": 1.0,
    "slat_angle": 180.0,
    "window_opening": 0.0,
}


def comfort_rate(steps, key, outside):
    occupied = [s for s in steps if s["occupied"]]
    return sum(1 for s in occupied if outside(s[key])) / len(occupied)


def test_a_constant_action_summed_from_info_equals_run_with_a_fixed_controller(octopus):
    sets = [f"--set={role}={value!r}" for role, value in CONSTANT.items()]
    cli = run_json(octopus, "run", "--controller", "fixed", *sets, "--period", TWO_DAYS)
    env = OctopusEnv(period=TWO_DAYS, action_space="continuous")
    action = np.array([CONSTANT[name] for name in env.action_names])
    steps = []
    try:
        # `run --controller fixed` warms EnergyPlus up at its fixed values.
        env.reset(options={"warm_up": action})
        while True:
            _, _, _, truncated, info = env.step(action)
            steps.append(info)
            if truncated:
                break
    finally:
        env.close()
    assert len(steps) == cli["steps"] == 192
    energy = sum(s["energy_kwh"] for s in steps)
    assert energy == pytest.approx(cli["energy_kwh"], rel=1e-9, abs=0)
    assert sum(s["hvac_kwh"] for s in steps) == pytest.approx(cli["hvac_kwh"], rel=1e-9, abs=0)
    assert comfort_rate(steps, "pmv", lambda pmv: abs(pmv) > 0.5) == cli["pmv"]["violation_rate"]
    assert comfort_rate(steps, "illuminance", lambda lux: not 500 <= lux <= 1000) == cli["illuminance"]["violation_rate"]
    mean_pmv = np.mean([s["pmv"] for s in steps if s["occupied"]])
    assert mean_pmv == pytest.approx(cli["pmv"]["mean"], rel=1e-9, abs=0)
    episode = steps[-1]["episode"]
    for key in ("energy_kwh", "hvac_kwh", "lights_kwh", "steps", "occupied_steps"):
        assert episode[key] == pytest.approx(cli[key], rel=1e-12, abs=0), key
    # BOPTEST's KPIs, the same keys as the command's; all but the timing the same values.
    assert episode["kpis"].keys() == cli["kpis"].keys()
    for key in cli["kpis"].keys() - {"time_rat"}:
        assert episode["kpis"][key] == pytest.approx(cli["kpis"][key], rel=1e-12, abs=0), key


def test_the_rule_book_in_python_equals_octopus_runs_table_for_chicagos_january(octopus):
    cli = run_json(octopus, "run", "--period", "january")
    assert cli["controller"] == "rule-based"
    episode = rule_based.run_episode(weather="chicago", period="january")
    assert episode["steps"] == cli["steps"] == 2976
    for key in ("energy_kwh", "hvac_kwh", "lights_kwh", "total_reward"):
        assert episode[key] == pytest.approx(cli[key], rel=1e-9, abs=0), key
    for measure in ("pmv", "illuminance", "co2"):
        assert episode[measure]["violation_rate"] == cli[measure]["violation_rate"], measure
        assert episode[measure]["mean"] == pytest.approx(cli[measure]["mean"], rel=1e-9, abs=0), measure


def test_a_building_brought_by_mapping_file_runs_through_the_env():
    env = OctopusEnv(model=ROOT / "tests" / "models" / "lab.toml", period=TWO_DAYS, action_space="continuous")
    try:
        assert env.action_names == ["heating_setpoint", "cooling_setpoint"]
        assert env.state_names == ["outdoor_temperature", "indoor_temperature"], "the paper's items the lab has"
        observation, _ = env.reset()
        assert observation.shape == (2,)
        total = 0.0
        while True:
            observation, _, _, truncated, info = env.step(np.array([21.0, 24.0]))
            total += info["energy_kwh"]
            if truncated:
                break
        assert info["episode"]["model"] == "lab"
        assert total == pytest.approx(info["episode"]["energy_kwh"], rel=1e-9)
        assert 18.0 < observation[1] < 26.0, "the lab's room follows the setpoints"
    finally:
        env.close()


@pytest.mark.parametrize("transport", ["api", "bcvtb"])
def test_a_building_written_with_hvac_templates_runs_through_the_env(transport):
    model = ROOT / "tests" / "models" / "lab_templates.toml"
    env = OctopusEnv(model=model, period=TWO_DAYS, action_space="continuous", transport=transport)
    try:
        env.reset()
        total = 0.0
        while True:
            _, _, _, truncated, info = env.step(np.array([21.0, 24.0]))
            total += info["energy_kwh"]
            if truncated:
                break
        assert info["episode"]["steps"] == 192
        assert total == pytest.approx(info["episode"]["energy_kwh"], rel=1e-9) and total > 0.0
    finally:
        env.close()
