"""Speed of ``skillsim/Guidance-v0`` beside Gymnasium's own ``Reacher-v5``.

    python benchmarks/bench_env.py [--steps 3000] [--vector-steps 300]

Prints one table with each goal of issue 12 beside its measured value (one thread; the
variants run interleaved, 3 rounds, best round each):
* wall time per *physics* step with a zero action: ours steps 33 physics steps of 1/990 s
  per env step, Reacher 2 of 10 ms, so the env steps are not comparable but the physics
  steps are; steps that end an episode are timed apart (ours computes the summary figures
  of ``skillsim run`` there);
* 8 copies of the env with the residual ``skill`` policy underneath: our vector env
  (``vectorization_mode="vector_entry_point"``, ``skillsim.batch``), Gymnasium's
  ``SyncVectorEnv``, and the 8 envs stepped one after the other. Needs ``gymnasium[mujoco]``
  (a dev dependency) for Reacher.
"""

from __future__ import annotations

import argparse
import math
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym
import numpy as np
import torch

import skillsim  # noqa: F401  (registers the env)


def per_step_seconds(env: gym.Env, steps: int, action: np.ndarray, seed: int) -> tuple:
    """The wall time per env step, s, over ``steps`` steps that do not end an episode; and
    the mean time of a step that ends one (ours computes the run's summary figures there).
    Resets are not timed."""
    env.reset(seed=seed)
    elapsed, done, ends = 0.0, 0, []
    while done < steps:
        started = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(action)
        took = time.perf_counter() - started
        if terminated or truncated:
            ends.append(took)
            env.reset(seed=seed)
        else:
            elapsed += took
            done += 1
    return elapsed / steps, float(np.mean(ends)) if ends else float("nan")


MAKE = {"id": "skillsim/Guidance-v0", "hand": "left", "duration_s": 60.0, "policy": "skill"}


def vector_seconds(count: int, steps: int, mode: str) -> float:
    """Wall time of ``steps`` env steps of ``count`` residual-skill envs, s: ``mode`` is a
    Gymnasium vectorization mode, or "alone" (the envs stepped one after the other)."""
    if mode != "alone":
        envs = gym.make_vec(num_envs=count, vectorization_mode=mode, **MAKE)
        envs.reset(seed=list(range(count)))
        actions = np.zeros((count, 3), dtype=np.float32)
        started = time.perf_counter()
        for _ in range(steps):
            envs.step(actions)
        elapsed = time.perf_counter() - started
        envs.close()
        return elapsed
    singles = [gym.make(**MAKE) for _ in range(count)]
    for k, env in enumerate(singles):
        env.reset(seed=k)
    zero = np.zeros(3, dtype=np.float32)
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
    per_step = {"ours": math.inf, "reacher": math.inf}
    vector = {"vector_entry_point": math.inf, "sync": math.inf, "alone": math.inf}
    ends = []
    for seed in range(3):  # interleaved rounds, the best of each
        step, end = per_step_seconds(ours, args.steps, np.zeros(3, np.float32), seed)
        per_step["ours"] = min(per_step["ours"], step)
        ends.append(end)
        step, _ = per_step_seconds(reacher, args.steps, np.zeros(2, np.float32), seed)
        per_step["reacher"] = min(per_step["reacher"], step)
        for mode in vector:
            vector[mode] = min(vector[mode], vector_seconds(8, args.vector_steps, mode))
    ours_physics = per_step["ours"] / ours.unwrapped.config.sim.steps_per_sample
    reacher_physics = per_step["reacher"] / reacher.unwrapped.frame_skip
    physics_ratio = ours_physics / reacher_physics
    speedup = vector["alone"] / vector["vector_entry_point"]
    rows = [
        ("Guidance-v0, zero action, per env step", 1e6 * per_step["ours"], "us", ""),
        ("Reacher-v5, zero action, per env step", 1e6 * per_step["reacher"], "us", ""),
        ("Guidance-v0 per physics step", 1e6 * ours_physics, "us", ""),
        ("Reacher-v5 per physics step", 1e6 * reacher_physics, "us", ""),
        ("ours / Reacher per physics step", physics_ratio, "ratio", "<= 0.35"),
        ("Guidance-v0 episode-ending step (summary figures)", 1e3 * min(ends), "ms", ""),
        ("8 x residual skill, our vector env", vector["vector_entry_point"], "s", ""),
        ("8 x residual skill, Gymnasium SyncVectorEnv", vector["sync"], "s", ""),
        ("8 x residual skill, one env after the other", vector["alone"], "s", ""),
        ("one after the other / our vector env", speedup, "ratio", ">= 3"),
        (
            "8 x residual skill, real-time factor (our vector env)",
            8 * args.vector_steps / 30.0 / vector["vector_entry_point"],
            "x",
            "",
        ),
    ]
    met = {"<= 0.35": physics_ratio <= 0.35, ">= 3": speedup >= 3.0}
    print(f"# torch {torch.__version__}, 1 thread; {args.steps} env steps, "
          f"{args.vector_steps} vector steps; best of 3 interleaved rounds")  # fmt: skip
    print(f"{'measure':54s} {'value':>10s} {'unit':6s} {'goal':>8s}")
    for name, value, unit, goal in rows:
        verdict = "" if not goal else ("met" if met[goal] else "NOT met")
        print(f"{name:54s} {value:10.3f} {unit:6s} {goal:>8s} {verdict}")


if __name__ == "__main__":
    main()
