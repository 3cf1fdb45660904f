"""Trajectory metrics (numpy only, SI units in, SI units out).

Spectral measures follow the paper (Sec. III): the Euclidean norm of the Fourier coefficients
in a band, 8-12 Hz for tremor and >= 13 Hz for noise. Before any FFT each axis is detrended
(least-squares line) and tapered with a Hann window; otherwise the path itself leaks into the
high bins (design.md §2). Coefficients are scaled by Parseval so that the band "energy" reads
as the RMS displacement in that band (m): a sinusoid of RMS r inside the band gives ~r.
"""

from __future__ import annotations

import numpy as np

TREMOR_BAND_HZ = (8.0, 12.0)
NOISE_BAND_HZ = (13.0, np.inf)


def detrend(x: np.ndarray) -> np.ndarray:
    """Remove the least-squares line along axis -2 of ``x`` (..., N, D)."""
    n = x.shape[-2]
    t = np.linspace(-1.0, 1.0, n)[:, None]
    centred = x - x.mean(axis=-2, keepdims=True)
    slope = np.sum(centred * t, axis=-2, keepdims=True) / np.sum(t * t)
    return centred - slope * t


def band_rms(x: np.ndarray, rate_hz: float, band_hz: tuple[float, float]) -> np.ndarray | float:
    """RMS displacement of ``x`` (..., N, D) in ``band_hz`` (inclusive), summed over the D
    axes; same unit as ``x``, shape (...). Detrended and Hann-tapered along N."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    n = x.shape[-2]
    window = np.hanning(n)[:, None]
    spectrum = np.fft.rfft(detrend(x) * window, axis=-2)
    freqs = np.fft.rfftfreq(n, 1.0 / rate_hz)
    weight = np.where((freqs == 0) | ((n % 2 == 0) & (freqs == freqs[-1])), 1.0, 2.0)
    in_band = (freqs >= band_hz[0]) & (freqs <= band_hz[1])
    power = np.sum(weight[in_band, None] * np.abs(spectrum[..., in_band, :]) ** 2, axis=(-2, -1))
    rms = np.sqrt(power / (n * np.sum(window**2)))
    return float(rms) if rms.ndim == 0 else rms


def tremor_energy(x: np.ndarray, rate_hz: float) -> float:
    """Tremor: RMS of ``x`` (N, 3) in 8-12 Hz."""
    return band_rms(x, rate_hz, TREMOR_BAND_HZ)


def noise_energy(x: np.ndarray, rate_hz: float) -> float:
    """Noise: RMS of ``x`` (N, 3) from 13 Hz to Nyquist (13-15 Hz at 30 Hz sampling)."""
    return band_rms(x, rate_hz, NOISE_BAND_HZ)


def approximate_entropy(x: np.ndarray, m: int = 2, r_factor: float = 0.2) -> float:
    """Approximate entropy (Pincus 1991) of a 1-D series ``x`` (N,).

    Embedding dimension ``m``, tolerance r = ``r_factor`` * std(x), Chebyshev distance,
    self-matches counted (the original definition). Lower is more regular.
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    if n <= m + 1:
        raise ValueError(f"approximate entropy needs more than {m + 1} samples, got {n}")
    r = r_factor * np.std(x)

    def phi(order: int) -> float:
        windows = np.lib.stride_tricks.sliding_window_view(x, order)
        count = windows.shape[0]
        matches = np.zeros(count)
        for start in range(0, count, 512):  # blocks keep memory at O(512 N)
            block = windows[start : start + 512]
            distance = np.max(np.abs(block[:, None, :] - windows[None, :, :]), axis=2)
            matches[start : start + 512] = np.sum(distance <= r, axis=1)
        return float(np.mean(np.log(matches / count)))

    return phi(m) - phi(m + 1)


def apen_3d(x: np.ndarray, m: int = 2, r_factor: float = 0.2) -> float:
    """Approximate entropy of a trajectory (N, 3): the mean over the three axes, each with its
    own tolerance r = ``r_factor`` * std of that axis."""
    x = np.asarray(x, dtype=float)
    return float(np.mean([approximate_entropy(x[:, k], m, r_factor) for k in range(x.shape[1])]))


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    """Root-mean-square Euclidean distance between trajectories ``a`` and ``b`` (N, 3)."""
    return float(np.sqrt(np.mean(np.sum((np.asarray(a) - np.asarray(b)) ** 2, axis=-1))))
