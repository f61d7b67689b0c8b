"""Stable-Baselines3's PPO on the office's discrete (branched) action space.

PPO's MultiDiscrete policy has one categorical head per branch, the
factorisation BDQ's branches make too. A short run shows the plumbing; a
useful agent needs hundreds of episodes.

    python python/examples/ppo_discrete.py --period 1/9-1/9 --episodes 2 --out ppo-octopus.zip

SB3's own curves go to ``--tensorboard`` (``runs/`` by default), where
``octopus train`` writes its event files too: ``tensorboard --logdir runs/``
shows both.
"""

import argparse

from stable_baselines3 import PPO

from octopus_gym import OctopusEnv


def train(
    period: str, episodes: int, out: str, levels=(33, 9, 9, 5), seed: int = 0, tensorboard: str | None = None
) -> PPO:
    """PPO trained for ``episodes`` episodes of ``period``, saved to ``out``;
    its curves logged under ``tensorboard`` (run ``ppo_N``), if given."""
    env = OctopusEnv(period=period, levels=list(levels), weather_variation={}, seed=seed)
    try:
        _, _ = env.reset()
        steps_per_episode = 0
        while True:
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            steps_per_episode += 1
            if terminated or truncated:
                break
        # One rollout per episode, learnt from in minibatches of a quarter.
        model = PPO(
            "MlpPolicy",
            env,
            n_steps=steps_per_episode,
            batch_size=max(steps_per_episode // 4, 1),
            n_epochs=4,
            seed=seed,
            verbose=0,
            device="cpu",
            tensorboard_log=tensorboard,
        )
        model.learn(total_timesteps=episodes * steps_per_episode, tb_log_name="ppo")
        model.save(out)
        return model
    finally:
        env.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--period", default="january")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--out", default="ppo-octopus.zip")
    parser.add_argument("--tensorboard", default="runs", help="where SB3's event files go")
    args = parser.parse_args()
    train(args.period, args.episodes, args.out, tensorboard=args.tensorboard)
    print(f"saved {args.out}")


if __name__ == "__main__":
    main()
