"""The paper's rule-based baseline written in Python, acted through the environment.

Heating 70 °F and cooling 74 °F, lights at full output in office hours
(weekdays 8:00-18:00) and off outside them, blind and window closed: the
rule book that ``octopus run --controller rule-based`` follows, here as a
Python policy over ``OctopusEnv``'s continuous actions. Its summary equals
``octopus run``'s table (python/tests/test_parity.py).

    python python/examples/rule_based.py --period january
"""

import argparse
import json
from datetime import datetime

import numpy as np

from octopus_gym import OctopusEnv


def celsius(fahrenheit: float) -> float:
    return (fahrenheit - 32.0) * 5.0 / 9.0


def in_office_hours(date: str) -> bool:
    clock = datetime.fromisoformat(date)
    hour = clock.hour + clock.minute / 60.0
    return clock.weekday() < 5 and 8.0 <= hour < 18.0


def rule_based_action(env: OctopusEnv, info: dict) -> np.ndarray:
    """The rule book's values for the step that starts at ``info["date"]``."""
    values = {
        "heating_setpoint": celsius(70.0),
        "cooling_setpoint": celsius(74.0),
        "dimming": 1.0 if in_office_hours(info["date"]) else 0.0,
        "slat_angle": 180.0,
        "window_opening": 0.0,
    }
    return np.array([values[name] for name in env.unwrapped.action_names], dtype=np.float64)


def run_episode(**env_kwargs) -> dict:
    """One episode under the rule book; the episode's summary (``run --json``'s keys)."""
    env = OctopusEnv(action_space="continuous", **env_kwargs)
    try:
        _, info = env.reset()
        while True:
            _, _, terminated, truncated, info = env.step(rule_based_action(env, info))
            if terminated or truncated:
                return info["episode"]
    finally:
        env.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weather", default="chicago")
    parser.add_argument("--period", default="january")
    args = parser.parse_args()
    summary = run_episode(weather=args.weather, period=args.period)
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
