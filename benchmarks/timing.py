"""What the benchmarks share: interleaved rounds, the best of each."""

from __future__ import annotations

from collections.abc import Callable


def best_of(repeats: int, variants: dict[str, Callable[[], float]]) -> dict[str, float]:
    """Each variant's best wall time over ``repeats`` interleaved rounds, s (a variant
    returns the wall time it measured)."""
    best = dict.fromkeys(variants, float("inf"))
    for _ in range(repeats):
        for name, run in variants.items():
            best[name] = min(best[name], run())
    return best


def best_ratios(
    repeats: int, floor: Callable[[], float], variants: dict[str, Callable[[], float]]
) -> tuple[dict[str, float], float]:
    """Each variant's best ratio to ``floor`` over ``repeats`` interleaved rounds, the floor
    timed right before and right after each run of a variant and their mean taken (a machine
    whose speed drifts moves both alike); and the floor's best wall time, s. Every callable
    returns the wall time it measured."""
    best = dict.fromkeys(variants, float("inf"))
    fastest = float("inf")
    for _ in range(repeats):
        for name, run in variants.items():
            before = floor()
            wall = run()
            after = floor()
            best[name] = min(best[name], wall / (0.5 * (before + after)))
            fastest = min(fastest, before, after)
    return best, fastest
