"""Train a PPO guidance agent on ``skillsim/Guidance-v0`` and compare it with the built-in
policies (needs the extra: ``pip install -c constraints.txt '.[rl]'``).

    python examples/train_ppo.py --steps 20000 --out ppo_guidance.zip
    skillsim compare --policies none,skill,ppo_guidance.zip --hands left --seeds 5

The budget is tiny for RL: this shows the pipeline (env -> agent -> saved model -> the same
loop as every other policy), not a tuned agent.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import torch
from stable_baselines3 import PPO

import skillsim  # noqa: F401  (registers skillsim/Guidance-v0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="environment steps")
    parser.add_argument("--duration", type=float, default=20.0, help="episode length, s")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="ppo_guidance.zip")
    args = parser.parse_args()
    torch.set_num_threads(1)
    env = gym.make("skillsim/Guidance-v0", hand="left", duration_s=args.duration)
    model = PPO("MlpPolicy", env, n_steps=512, batch_size=128, seed=args.seed, verbose=0)
    model.learn(total_timesteps=args.steps)
    model.save(args.out)
    print(f"saved {args.out}; run it with: skillsim run --hand left --guidance {args.out}")


if __name__ == "__main__":
    main()
