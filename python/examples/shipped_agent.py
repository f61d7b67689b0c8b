"""A trained Octopus agent acted through the environment, from Python alone.

``octopus export`` writes the checkpoint's greedy network as TorchScript;
``checkpoint_settings`` gives the environment the agent's state items,
levels and rules. Python then needs no Rust agent code: each step it feeds
the observation to the network and takes each branch's best level. Over the
same days this runs as ``octopus eval --checkpoint`` does (python/tests).

    python python/examples/shipped_agent.py \\
        --checkpoint energyplus_models/octopus_office/agents/chicago/bdq --period 1/9-1/10
"""

import argparse
import json
import os
import subprocess
import tempfile

import numpy as np
import torch

from octopus_gym import OctopusEnv, checkpoint_settings


def export(checkpoint: str, out: str, octopus: str = "target/release/octopus") -> str:
    """The checkpoint's greedy network as TorchScript, written by ``octopus export``."""
    subprocess.run([octopus, "export", "--checkpoint", checkpoint, "--out", out], check=True)
    return out


def greedy(network: torch.jit.ScriptModule, observation: np.ndarray, branch_sizes: list[int]) -> np.ndarray:
    """Each branch's best level; of equals the first, as the Rust agent chooses."""
    with torch.no_grad():
        advantages = network(torch.from_numpy(observation).reshape(1, -1))[0]
    return np.array([int(torch.argmax(part)) for part in torch.split(advantages, branch_sizes)])


def run_episode(checkpoint: str, octopus: str = "target/release/octopus", **env_kwargs) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        network = torch.jit.load(export(checkpoint, os.path.join(folder, "greedy.pt"), octopus))
    env = OctopusEnv(**checkpoint_settings(checkpoint), **env_kwargs)
    sizes = [int(n) for n in env.action_space.nvec]
    try:
        observation, _ = env.reset()
        while True:
            observation, _, terminated, truncated, info = env.step(greedy(network, observation, sizes))
            if terminated or truncated:
                return info["episode"]
    finally:
        env.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", default="energyplus_models/octopus_office/agents/chicago/bdq")
    parser.add_argument("--weather", default="chicago")
    parser.add_argument("--period", default="january")
    parser.add_argument("--octopus", default="target/release/octopus")
    args = parser.parse_args()
    print(json.dumps(run_episode(args.checkpoint, args.octopus, weather=args.weather, period=args.period)))


if __name__ == "__main__":
    main()
