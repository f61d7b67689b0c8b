"""Vector environments: N environments in N processes run N EnergyPlus at
once, each in its own folder, on its own seed (over BCVTB, where each is a
process to count)."""

import time

import numpy as np
from gymnasium.vector import AsyncVectorEnv

from conftest import energyplus_processes
from octopus_gym import OctopusEnv

ONE_DAY = "1/9-1/9"


def make_env():
    return OctopusEnv(period=ONE_DAY, weather_variation={}, action_space="continuous", transport="bcvtb")


def test_an_async_vector_env_of_two_runs_two_energyplus_at_once_on_distinct_seeds():
    envs = AsyncVectorEnv([make_env, make_env])
    try:
        observations, infos = envs.reset(seed=7)
        live = energyplus_processes("octopus-env-")
        assert len(live) >= 2, f"two EnergyPlus at once: {live}"
        folders = {entry.split("--output-directory ")[1].split()[0] for entry in live}
        assert len(folders) >= 2, f"each in its own folder: {live}"
        # Seeds 7 and 8 vary the weather differently from the first hour on.
        action = np.tile(np.array([21.0, 24.0, 1.0, 180.0, 0.0]), (2, 1))
        for _ in range(8):
            observations, _, _, _, infos = envs.step(action)
        assert observations[0][0] != observations[1][0], "distinct outdoor temperatures"
        steps = 8
        while True:
            observations, _, _, truncated, infos = envs.step(action)
            steps += 1
            if truncated.all():
                break
        assert steps == 96
        assert infos["episode"]["steps"].tolist() == [96, 96]
    finally:
        envs.close()
    deadline = time.monotonic() + 10
    while energyplus_processes("octopus-env-") and time.monotonic() < deadline:
        time.sleep(0.1)
    assert energyplus_processes("octopus-env-") == []


def test_stable_baselines3_subproc_vec_env_steps_two_envs():
    from stable_baselines3.common.vec_env import SubprocVecEnv

    envs = SubprocVecEnv([make_env, make_env])
    try:
        envs.seed(3)
        observations = envs.reset()
        assert observations.shape == (2, 15)
        for _ in range(4):
            observations, rewards, dones, infos = envs.step(np.array([envs.action_space.sample()] * 2))
        assert rewards.shape == (2,) and not dones.any()
        assert infos[0]["date"] == "2017-01-09T01:00:00"
    finally:
        envs.close()


def test_threads_overlap_because_a_step_lets_the_gil_go():
    """With a switch interval longer than the test, a Python thread gives the
    GIL up only where a call releases it: the two threads' steps interleave
    only if each step does."""
    import sys
    import threading

    order = []
    envs = [OctopusEnv(period=ONE_DAY), OctopusEnv(period=ONE_DAY)]
    barrier = threading.Barrier(2)

    def episode(name, env):
        env.reset(seed=0)
        # Sampled beforehand: numpy's generator lets the GIL go too.
        actions = [env.action_space.sample() for _ in range(96)]
        barrier.wait()
        for action in actions:
            truncated = env.step(action)[3]
            order.append(name)
            if truncated:
                return

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1000.0)
    try:
        threads = [threading.Thread(target=episode, args=(name, env)) for name, env in zip("ab", envs)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
    finally:
        sys.setswitchinterval(interval)
        for env in envs:
            env.close()
    assert order.count("a") == order.count("b") == 96
    switches = sum(1 for x, y in zip(order, order[1:]) if x != y)
    assert switches > 10, f"the threads took turns only {switches} times: {''.join(order)}"
