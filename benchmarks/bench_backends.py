"""The same 24-trial comparison on the local process pool and on a local Ray of 2 CPUs.

    python benchmarks/bench_backends.py [--repeats 3] [--duration 30]

The comparison is ``skillsim compare --policies none,skill,damping --hands left,right
--seeds 4 --duration 30`` (24 trials, 3 jobs of 8 lock-step trials). Ray's start-up is
counted apart: ``ray.init`` and the first sweep (its worker processes start and import
skillsim) are printed on their own; the sweeps compared then run interleaved, ``--repeats``
rounds, best round each, on the pool (2 processes) and on the Ray already up. Prints both
times, their ratio, and whether the rows are the same.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import ray
from timing import best_of

from skillsim import compare
from skillsim.jobs import Backend


def timed(run) -> tuple[float, object]:
    """Wall time of ``run()`` (s) and what it returned."""
    started = time.perf_counter()
    out = run()
    return time.perf_counter() - started, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--duration", type=float, default=30.0)
    args = parser.parse_args()
    print(f"{platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}")
    config = compare.CompareConfig(
        policies=("none", "skill", "damping"),
        hands=("left", "right"),
        seeds=4,
        duration_s=args.duration,
    )
    local, on_ray = Backend(workers=2), Backend("ray", workers=2)
    init_s, _ = timed(
        lambda: ray.init(
            address="local", num_cpus=2, include_dashboard=False, logging_level="ERROR"
        )
    )
    first_s, ray_rows = timed(lambda: compare.run(config, on_ray))
    rows: dict[str, list] = {}

    def sweep(name: str, backend: Backend) -> float:
        seconds, rows[name] = timed(lambda: compare.run(config, backend))
        return seconds

    best = best_of(
        args.repeats, {"local": lambda: sweep("local", local), "ray": lambda: sweep("ray", on_ray)}
    )
    shutdown_s, _ = timed(ray.shutdown)
    trials = len(ray_rows)
    same = rows["local"] == rows["ray"] == ray_rows
    print(f"{'measure':<52} {'value':>10}")
    print(f"{'trials per sweep (' + str(args.duration) + ' s each)':<52} {trials:>10}")
    print(f"{'Ray start-up: ray.init, 2 CPUs, s':<52} {init_s:>10.2f}")
    print(f"{'Ray start-up: first sweep (workers start), s':<52} {first_s:>10.2f}")
    print(f"{'Ray shutdown, s':<52} {shutdown_s:>10.2f}")
    print(f"{'local pool (2 processes): sweep, best, s':<52} {best['local']:>10.2f}")
    print(f"{'local Ray (2 CPUs, started): sweep, best, s':<52} {best['ray']:>10.2f}")
    print(f"{'Ray / local pool, wall time':<52} {best['ray'] / best['local']:>9.2f}x")
    print(f"{'  trials per second, local / Ray':<52} "
          f"{trials / best['local']:>4.1f} / {trials / best['ray']:.1f}")  # fmt: skip
    print(f"{'same rows on both back-ends':<52} {same!s:>10}")


if __name__ == "__main__":
    main()
