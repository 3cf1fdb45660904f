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
