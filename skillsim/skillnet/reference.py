"""A reference skill classifier with hand-made features: SkillNet must do at least as well.

Features of a window (W, 3, N) at 30 Hz, all on a log scale and invariant to the axis order:
band RMS displacement (detrended, Hann-tapered; summed over axes) in 0.05-2, 2-6, 6-8, 8-12
and 12-15 Hz, RMS jerk (third difference), and path length. Standardised, then an
L2-regularised logistic regression fitted by Newton's method.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from skillsim.metrics import band_rms

BANDS_HZ = ((0.05, 2.0), (2.0, 6.0), (6.0, 8.0), (8.0, 12.0), (12.0, 15.0))
FEATURES = (*(f"band_{lo:g}_{hi:g}_hz" for lo, hi in BANDS_HZ), "jerk_rms", "path_length")


def features(x: np.ndarray, rate_hz: float = 30.0) -> np.ndarray:
    """Hand-made features (W, 7) of windows ``x`` (W, 3, N) in m."""
    x = np.asarray(x, dtype=float)
    samples = np.swapaxes(x, 1, 2)  # (W, N, 3)
    columns = [np.log(band_rms(samples, rate_hz, band) + 1e-12) for band in BANDS_HZ]
    jerk = np.diff(samples, n=3, axis=1) * rate_hz**3
    columns.append(np.log(np.sqrt(np.mean(np.sum(jerk**2, axis=2), axis=1)) + 1e-12))
    steps = np.linalg.norm(np.diff(samples, axis=1), axis=2)
    columns.append(np.log(steps.sum(axis=1) + 1e-12))
    return np.stack(columns, axis=1)


@dataclasses.dataclass
class LogisticRegression:
    """Logistic regression on standardised features; ``predict`` gives P(label == 1)."""

    l2: float = 1e-2
    mean: np.ndarray | None = None
    scale: np.ndarray | None = None
    weights: np.ndarray | None = None

    def fit(self, f: np.ndarray, y: np.ndarray, iterations: int = 50) -> LogisticRegression:
        """Fit on features ``f`` (W, D) and labels ``y`` (W,) in {0, 1}."""
        self.mean, self.scale = f.mean(axis=0), f.std(axis=0) + 1e-12
        design = self._design(f)
        w = np.zeros(design.shape[1])
        penalty = self.l2 * np.eye(len(w))
        penalty[0, 0] = 0.0  # no penalty on the intercept
        for _ in range(iterations):
            p = 1.0 / (1.0 + np.exp(-design @ w))
            gradient = design.T @ (p - y) / len(y) + penalty @ w
            hessian = (design * (p * (1 - p))[:, None]).T @ design / len(y) + penalty
            step = np.linalg.solve(hessian, gradient)
            w -= step
            if np.abs(step).max() < 1e-10:
                break
        self.weights = w
        return self

    def predict(self, f: np.ndarray) -> np.ndarray:
        """P(label == 1) for features ``f`` (W, D); shape (W,)."""
        if self.weights is None:
            raise RuntimeError("fit the classifier first")
        return 1.0 / (1.0 + np.exp(-self._design(f) @ self.weights))

    def _design(self, f: np.ndarray) -> np.ndarray:
        standardised = (f - self.mean) / self.scale
        return np.hstack([np.ones((len(f), 1)), standardised])
