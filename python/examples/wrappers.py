"""Gymnasium's standard wrappers over the environment: observation and reward
normalisation, and episode statistics.

    python python/examples/wrappers.py --period 1/9-1/9
"""

import argparse

import gymnasium
from gymnasium.wrappers import NormalizeObservation, NormalizeReward, RecordEpisodeStatistics

import octopus_gym  # noqa: F401  (registers octopus/Office-v0)


def run_episode(period: str, seed: int = 0) -> dict:
    """One random episode through the wrappers; its statistics (return, length, time)."""
    env = gymnasium.make("octopus/Office-v0", period=period)
    # info["episode"] is Octopus's own summary at the last step, so the
    # statistics go under another key.
    env = RecordEpisodeStatistics(NormalizeReward(NormalizeObservation(env)), stats_key="episode_statistics")
    try:
        env.reset(seed=seed)
        env.action_space.seed(seed)
        while True:
            _, _, terminated, truncated, info = env.step(env.action_space.sample())
            if terminated or truncated:
                return info["episode_statistics"]
    finally:
        env.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--period", default="1/9-1/9")
    args = parser.parse_args()
    statistics = run_episode(args.period)
    print(f"return {float(statistics['r']):.2f} over {int(statistics['l'])} steps in {float(statistics['t']):.2f} s")


if __name__ == "__main__":
    main()
