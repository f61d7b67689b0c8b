"""Environment steps per second, beside `octopus run`'s, on this machine.

    .venv/bin/python python/benchmarks/steps_per_second.py [--period january] [--runs 3]

Prints, for one period and in one run:
- `octopus run` (rule-based), one environment under the same rule book
  written in Python (python/examples/rule_based.py: the same actions, so
  the same work for EnergyPlus), and one under a random policy: steps per
  second over the whole episode (EnergyPlus's start-up included) and over
  the session alone (`session_wall_s`). A random policy moves the blind
  every step, which costs EnergyPlus itself more than a still one;
- Gymnasium's AsyncVectorEnv over 1, 2 and 4 environments under a random
  policy: steps per second of all of them together, and the speed-up on 1.
Medians over --runs repetitions, alternated so that drifts hit all alike.
"""

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

from gymnasium.vector import AsyncVectorEnv

from octopus_gym import OctopusEnv

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python" / "examples"))
import rule_based  # noqa: E402


def cli_run(period: str) -> tuple[float, float, int]:
    started = time.perf_counter()
    done = subprocess.run(
        [str(ROOT / "target" / "release" / "octopus"), "run", "--period", period, "--json"],
        check=True, capture_output=True, text=True, cwd=ROOT,
    )
    wall = time.perf_counter() - started
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    return wall, summary["session_wall_s"], summary["steps"]


def env_run(period: str, seed: int, policy: str) -> tuple[float, float, int]:
    env = OctopusEnv(period=period, action_space="continuous" if policy == "rule-based" else "discrete")
    env.action_space.seed(seed)
    try:
        started = time.perf_counter()
        _, info = env.reset(seed=seed)
        steps = 0
        while True:
            if policy == "rule-based":
                action = rule_based.rule_based_action(env, info)
            else:
                action = env.action_space.sample()
            _, _, _, truncated, info = env.step(action)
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
    runs = {"octopus run (rule-based)": [], "OctopusEnv (rule-based)": [], "OctopusEnv (random)": []}
    vectors = {1: [], 2: [], 4: []}
    for run in range(args.runs):
        runs["octopus run (rule-based)"].append(cli_run(args.period))
        runs["OctopusEnv (rule-based)"].append(env_run(args.period, run, "rule-based"))
        runs["OctopusEnv (random)"].append(env_run(args.period, run, "random"))
        for n in vectors:
            vectors[n].append(vector_run(args.period, n, run))
    median = statistics.median
    print(f"period {args.period}, {args.runs} runs each, medians")
    rates = {}
    for name, results in runs.items():
        whole = median(steps / wall for wall, _, steps in results)
        session = median(steps / session for _, session, steps in results)
        rates[name] = (whole, session)
        cli_whole, cli_session = rates["octopus run (rule-based)"]
        print(f"{name:<26} {whole:6.0f} steps/s whole run ({whole / cli_whole:.2f} of the CLI's), "
              f"{session:6.0f} steps/s session ({session / cli_session:.2f})")
    base = median(vectors[1])
    for n, vector_rates in vectors.items():
        print(f"AsyncVectorEnv x{n} (random) {median(vector_rates):6.0f} steps/s ({median(vector_rates) / base:.2f}x x1)")
    print(json.dumps({"rates": rates, "vector": {n: median(r) for n, r in vectors.items()},
                      "all": {"runs": runs, "vector": vectors}}))


if __name__ == "__main__":
    main()
