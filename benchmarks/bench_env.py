"""Speed of ``skillsim/Guidance-v0`` beside Gymnasium's own ``Reacher-v5``.

    python benchmarks/bench_env.py [--steps 3000]

Prints one table (median of 3 runs, one thread):
* wall time per *physics* step with a zero action: ours steps 33 physics steps of 1/990 s
  per env step, Reacher 2 of 10 ms, so the env steps are not comparable but the physics
  steps are (goal: ours at most half of Reacher's); steps that end an episode are timed
  apart (ours computes the summary figures of ``skillsim run`` there);
* 8 copies of the env with the residual ``skill`` policy underneath, as a synchronous vector
  env vs the same 8 envs stepped one after the other (SkillNet is called per env, not
  batched). Needs ``gymnasium[mujoco]`` (a dev dependency) for Reacher.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym
import numpy as np
import torch

import skillsim  # noqa: F401  (registers the env)


def per_step_seconds(env: gym.Env, steps: int, action: np.ndarray) -> tuple[float, float]:
    """Median over 3 runs of the wall time per env step, s, over the steps that do not end
    an episode; and the mean time of a step that ends one (ours computes the run's summary
    figures there). Resets are not timed."""
    times, ends = [], []
    for repeat in range(3):
        env.reset(seed=repeat)
        elapsed, done = 0.0, 0
        while done < steps:
            started = time.perf_counter()
            _, _, terminated, truncated, _ = env.step(action)
            took = time.perf_counter() - started
            if terminated or truncated:
                ends.append(took)
                env.reset(seed=repeat)
            else:
                elapsed += took
                done += 1
        times.append(elapsed / steps)
    return statistics.median(times), float(np.mean(ends)) if ends else float("nan")


def vector_seconds(count: int, steps: int, vectorised: bool) -> float:
    """Wall time of ``steps`` env steps of ``count`` residual-skill envs, s."""
    make = {"id": "skillsim/Guidance-v0", "hand": "left", "duration_s": 60.0, "policy": "skill"}
    zero = np.zeros(3, dtype=np.float32)
    if vectorised:
        envs = gym.make_vec(num_envs=count, vectorization_mode="sync", **make)
        envs.reset(seed=list(range(count)))
        started = time.perf_counter()
        for _ in range(steps):
            envs.step(np.zeros((count, 3), dtype=np.float32))
        elapsed = time.perf_counter() - started
        envs.close()
        return elapsed
    singles = [gym.make(**make) for _ in range(count)]
    for k, env in enumerate(singles):
        env.reset(seed=k)
    started = time.perf_counter()
    for env in singles:
        for _ in range(steps):
            env.step(zero)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--vector-steps", type=int, default=300)
    args = parser.parse_args()
    torch.set_num_threads(1)
    ours = gym.make("skillsim/Guidance-v0", hand="left")
    reacher = gym.make("Reacher-v5")
    ours_step, ours_end = per_step_seconds(ours, args.steps, np.zeros(3, dtype=np.float32))
    reacher_step, _ = per_step_seconds(reacher, args.steps, np.zeros(2, dtype=np.float32))
    ours_physics = ours_step / ours.unwrapped.config.sim.steps_per_sample
    reacher_physics = reacher_step / reacher.unwrapped.frame_skip
    vector = vector_seconds(8, args.vector_steps, vectorised=True)
    sequential = vector_seconds(8, args.vector_steps, vectorised=False)
    rows = [
        ("Guidance-v0, zero action, per env step", 1e6 * ours_step, "us"),
        ("Reacher-v5, zero action, per env step", 1e6 * reacher_step, "us"),
        ("Guidance-v0 per physics step", 1e6 * ours_physics, "us"),
        ("Reacher-v5 per physics step", 1e6 * reacher_physics, "us"),
        ("ratio ours / Reacher per physics step", ours_physics / reacher_physics, ""),
        ("Guidance-v0 episode-ending step (summary figures)", 1e3 * ours_end, "ms"),
        ("8 x residual skill, sync vector env", vector, "s"),
        ("8 x residual skill, one env after the other", sequential, "s"),
        ("vector / sequential", vector / sequential, ""),
        (
            "8 x residual skill, real-time factor (vector)",
            8 * args.vector_steps / 30.0 / vector,
            "x",
        ),
    ]
    print(f"# torch {torch.__version__}, 1 thread; {args.steps} env steps, median of 3")
    for name, value, unit in rows:
        print(f"{name:50s} {value:10.3f} {unit}")


if __name__ == "__main__":
    main()
