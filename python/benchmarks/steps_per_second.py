"""Environment steps per second, beside `octopus run`'s, on this machine.

    .venv/bin/python python/benchmarks/steps_per_second.py [--period january] [--runs 3]

Prints, for one period and in one run:
- `octopus run` (rule-based) and one environment under a random policy:
  steps per second over the whole episode (EnergyPlus's start-up included)
  and over the session alone (`session_wall_s`);
- Gymnasium's AsyncVectorEnv over 1, 2 and 4 environments under a random
  policy: steps per second of all of them together, and the speed-up on 1.
Medians over --runs repetitions, alternated so that drifts hit all alike.
"""

import argparse
import json
import statistics
import subprocess
import time
from pathlib import Path

import numpy as np
from gymnasium.vector import AsyncVectorEnv

from octopus_gym import OctopusEnv

ROOT = Path(__file__).resolve().parents[2]


def cli_run(period: str) -> tuple[float, float, int]:
    started = time.perf_counter()
    done = subprocess.run(
        [str(ROOT / "target" / "release" / "octopus"), "run", "--period", period, "--json"],
        check=True, capture_output=True, text=True, cwd=ROOT,
    )
    wall = time.perf_counter() - started
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    return wall, summary["session_wall_s"], summary["steps"]


def env_run(period: str, seed: int) -> tuple[float, float, int]:
    env = OctopusEnv(period=period)
    env.action_space.seed(seed)
    try:
        started = time.perf_counter()
        env.reset(seed=seed)
        steps = 0
        while True:
            _, _, _, truncated, info = env.step(env.action_space.sample())
            steps += 1
            if truncated:
                break
        wall = time.perf_counter() - started
        return wall, info["episode"]["session_wall_s"], steps
    finally:
        env.close()


def vector_run(period: str, n: int, seed: int) -> float:
    envs = AsyncVectorEnv([lambda: OctopusEnv(period=period) for _ in range(n)])
    envs.action_space.seed(seed)
    try:
        started = time.perf_counter()
        envs.reset(seed=seed)
        steps = 0
        while True:
            _, _, _, truncated, _ = envs.step(envs.action_space.sample())
            steps += n
            if truncated.all():
                break
        return steps / (time.perf_counter() - started)
    finally:
        envs.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--period", default="january")
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    cli, env = [], []
    vectors = {1: [], 2: [], 4: []}
    for run in range(args.runs):
        cli.append(cli_run(args.period))
        env.append(env_run(args.period, run))
        for n in vectors:
            vectors[n].append(vector_run(args.period, n, run))
    median = statistics.median
    cli_rate = median(steps / wall for wall, _, steps in cli)
    env_rate = median(steps / wall for wall, _, steps in env)
    cli_session = median(steps / session for _, session, steps in cli)
    env_session = median(steps / session for _, session, steps in env)
    print(f"period {args.period}, {args.runs} runs each, medians")
    print(f"octopus run (rule-based): {cli_rate:7.0f} steps/s whole run, {cli_session:7.0f} steps/s session")
    print(f"OctopusEnv (random):      {env_rate:7.0f} steps/s whole run, {env_session:7.0f} steps/s session"
          f"  ({env_rate / cli_rate:.2f} and {env_session / cli_session:.2f} of the CLI's)")
    base = median(vectors[1])
    for n, rates in vectors.items():
        print(f"AsyncVectorEnv x{n}:        {median(rates):7.0f} steps/s  ({median(rates) / base:.2f}x one env)")
    print(json.dumps({"cli": cli_rate, "env": env_rate, "cli_session": cli_session, "env_session": env_session,
                      "vector": {n: median(r) for n, r in vectors.items()}, "all": {"cli": cli, "env": env,
                      "vector": vectors}}))


if __name__ == "__main__":
    main()
