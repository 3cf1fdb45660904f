"""Statistics as training studies report them, on ``scipy.stats``: a group's mean with its
95 % confidence interval, and a contrast between two groups as the difference with its 95 %
confidence interval, a standardised effect size (Hedges' g; d_z for paired learners), the
two-sided p-value, and the equivalence (TOST) and non-inferiority tests against a smallest
effect of interest that the study declares before it runs (Lakens 2017). Welch's t for
independent groups (a between-subject design), the paired t for the same learners.

A verdict reads the intervals, not a threshold on the standard error:

* ``"differs"``: the 95 % CI of the difference excludes 0;
* ``"equivalent"``: both one-sided tests reject at 5 % (the 90 % CI lies within ±SESOI);
* ``"inconclusive"``: neither (the study cannot tell).

``p_not_lower`` and ``p_not_higher``: the non-inferiority tests, small when the first group
is not SESOI lower (better, for an error) / not SESOI higher than the second.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy import stats

#: the confidence of the intervals and the level of the tests
CONFIDENCE = 0.95
ALPHA = 1.0 - CONFIDENCE


def _finite(values: Sequence[float | None]) -> np.ndarray:
    return np.array([v for v in values if v is not None and math.isfinite(v)], dtype=float)


def describe(values: Sequence[float | None]) -> dict[str, Any]:
    """``n``, ``mean``, ``std`` (ddof 1) and the 95 % confidence interval ``ci`` of the mean
    (Student's t) of the finite ``values``; None where there are too few."""
    data = _finite(values)
    n = int(data.size)
    mean = float(data.mean()) if n else None
    std = float(data.std(ddof=1)) if n > 1 else None
    ci = None
    if n > 1:
        half = stats.t.ppf(1 - ALPHA / 2, n - 1) * std / math.sqrt(n)
        ci = [mean - half, mean + half]
    return {"n": n, "mean": mean, "std": std, "ci": ci}


def mean_std_text(
    mean: float | None,
    std: float | None,
    digits: tuple[int, int] = (4, 2),
    sep: str = " ± ",
    single: str = " (n = 1)",
) -> str:
    """``mean ± std`` to ``digits`` significant digits; the mean and ``single`` where the
    std is undefined (None or NaN: one value), and ``n/a`` without a mean."""
    if mean is None or not math.isfinite(mean):
        return "n/a"
    text = f"{mean:.{digits[0]}g}"
    if std is None or not math.isfinite(std):
        return text + single
    return f"{text}{sep}{std:.{digits[1]}g}"


def _effect_size(a: np.ndarray, b: np.ndarray, paired: bool) -> float | None:
    """Hedges' g of a - b (pooled SD, small-sample corrected), or d_z of the pairs' differences
    when ``paired``; None without spread."""
    if paired:
        spread = float((a - b).std(ddof=1))
        return float((a - b).mean() / spread) if spread > 0 else None
    pooled = math.sqrt(
        ((a.size - 1) * a.var(ddof=1) + (b.size - 1) * b.var(ddof=1)) / (a.size + b.size - 2)
    )
    correction = 1 - 3 / (4 * (a.size + b.size) - 9)  # Hedges' small-sample factor
    return float((a.mean() - b.mean()) / pooled * correction) if pooled > 0 else None


def _pairs(first: Sequence[float | None], second: Sequence[float | None]) -> np.ndarray:
    """(2, n) the pairs of ``first`` and ``second`` (in learner order) where both are finite."""
    kept = [
        (a, b)
        for a, b in zip(first, second, strict=True)
        if a is not None and b is not None and math.isfinite(a) and math.isfinite(b)
    ]
    return np.array(kept, dtype=float).reshape(-1, 2).T


def _exact(difference: float, smallest_effect: float) -> dict[str, Any]:
    """A contrast's figures when every learner gives the same value: the difference is
    known exactly, so every test is decided (p 0 or 1)."""
    return {
        "difference": difference,
        "ci": [difference, difference],
        "p": 0.0 if difference else 1.0,
        "p_equivalence": 0.0 if abs(difference) < smallest_effect else 1.0,
        "p_not_lower": 0.0 if difference > -smallest_effect else 1.0,
        "p_not_higher": 0.0 if difference < smallest_effect else 1.0,
        "verdict": "differs" if difference else "equivalent",
    }


def contrast(
    first: Sequence[float | None],
    second: Sequence[float | None],
    smallest_effect: float,
    paired: bool = False,
) -> dict[str, Any]:
    """``first`` - ``second`` (per learner when ``paired``: the lists in learner order): the
    difference of means with its 95 % CI, Hedges' g (independent) or d_z (paired), the
    two-sided p, the TOST p for equivalence within ±``smallest_effect``, ``p_not_lower``
    (small: the first is not lower by SESOI or more, non-inferiority) and its mirror
    ``p_not_higher``, and the verdict. None figures where there are too few learners."""
    a, b = _pairs(first, second) if paired else (_finite(first), _finite(second))
    out: dict[str, Any] = {
        "n": [int(a.size), int(b.size)],
        "paired": paired,
        "smallest_effect": smallest_effect,
        "difference": None,
        "ci": None,
        "effect_size": None,
        "p": None,
        "p_equivalence": None,
        "p_not_lower": None,
        "p_not_higher": None,
        "verdict": "inconclusive",
    }
    if a.size < 2 or b.size < 2:
        return out
    difference = float(a.mean() - b.mean())
    spread = (a - b).std() if paired else max(a.std(), b.std())
    if spread == 0:  # every learner the same: an exact difference
        return out | _exact(difference, smallest_effect)

    def test(shift: float = 0.0, alternative: str = "two-sided"):
        if paired:
            return stats.ttest_rel(a - shift, b, alternative=alternative)
        return stats.ttest_ind(a - shift, b, equal_var=False, alternative=alternative)

    two_sided = test()
    interval = two_sided.confidence_interval(CONFIDENCE)
    not_lower = float(test(-smallest_effect, "greater").pvalue)  # H0: diff <= -SESOI
    not_higher = float(test(smallest_effect, "less").pvalue)  # H0: diff >= +SESOI
    out.update(
        difference=difference,
        ci=[float(interval.low), float(interval.high)],
        effect_size=_effect_size(a, b, paired),
        p=float(two_sided.pvalue),
        p_equivalence=max(not_lower, not_higher),
        p_not_lower=not_lower,
        p_not_higher=not_higher,
    )
    if interval.low > 0 or interval.high < 0:
        out["verdict"] = "differs"
    elif out["p_equivalence"] < ALPHA:
        out["verdict"] = "equivalent"
    return out


def linear_contrast(
    groups: Sequence[Sequence[float | None]], weights: Sequence[float]
) -> dict[str, Any]:
    """The contrast sum_i w_i mean_i of independent ``groups`` (an interaction of a 2 x 2
    design: weights 1, -1, -1, 1) with its 95 % CI and two-sided p, on Welch-Satterthwaite
    degrees of freedom (unequal variances); None figures where a group has fewer than two
    learners."""
    data = [_finite(g) for g in groups]
    out: dict[str, Any] = {"n": [int(d.size) for d in data], "estimate": None, "ci": None}
    out["p"] = None
    if any(d.size < 2 for d in data):
        return out
    estimate = float(sum(w * d.mean() for w, d in zip(weights, data, strict=True)))
    parts = [w * w * d.var(ddof=1) / d.size for w, d in zip(weights, data, strict=True)]
    se = math.sqrt(sum(parts))
    if se == 0:
        return {**out, "estimate": estimate, "ci": [estimate, estimate], "p": float(estimate == 0)}
    df = sum(parts) ** 2 / sum(v * v / (d.size - 1) for v, d in zip(parts, data, strict=True))
    half = float(stats.t.ppf(1 - ALPHA / 2, df)) * se
    p = float(2 * stats.t.sf(abs(estimate) / se, df))
    return {**out, "estimate": estimate, "ci": [estimate - half, estimate + half], "p": p}


def sentence(result: dict[str, Any], unit: str = "mm") -> str:
    """One line of a contrast: the difference, its CI, the effect size and the verdict."""
    if result["difference"] is None:
        return "too few learners"
    low, high = result["ci"]
    size = "" if result["effect_size"] is None else f", g = {result['effect_size']:+.2f}"
    return (
        f"{result['difference']:+.3f} {unit} [{low:+.3f}, {high:+.3f}]{size}, "
        f"p = {result['p']:.3g}; TOST ±{result['smallest_effect']:g} {unit}: "
        f"p = {result['p_equivalence']:.3g} → {result['verdict']}"
    )
