"""Trajectory metrics (numpy only, SI units in, SI units out).

Spectral measures follow the paper (Sec. III): the Euclidean norm of the Fourier coefficients
in a band, 8-12 Hz for tremor and >= 13 Hz for noise. Before any FFT each axis is detrended
(least-squares line) and tapered with a Hann window; otherwise the path itself leaks into the
high bins. Coefficients are scaled by Parseval so that the band "energy" reads
as the RMS displacement in that band (m): a sinusoid of RMS r inside the band gives ~r.

Approximate entropy of a trajectory is the mean of the per-axis ApEn, each axis with its own
tolerance (r = 0.2 std of that axis). Smoothness: SPARC (spectral arc length of the speed
profile, Balasubramanian et al. 2015) and LDLJ (log dimensionless jerk, Hogan & Sternad 2009);
both are "higher is smoother" (values closer to zero).
"""

from __future__ import annotations

import functools
import math

import numpy as np

TREMOR_BAND_HZ = (8.0, 12.0)
NOISE_BAND_HZ = (13.0, np.inf)


def detrend(x: np.ndarray) -> np.ndarray:
    """Remove the least-squares line along axis -2 of ``x`` (..., N, D)."""
    t, t_squares = _line(x.shape[-2])
    centred = x - x.mean(axis=-2, keepdims=True)
    slope = np.sum(centred * t, axis=-2, keepdims=True) / t_squares
    return centred - slope * t


@functools.cache
def _line(n: int) -> tuple[np.ndarray, np.floating]:
    """The time axis t in [-1, 1] (n, 1) of :func:`detrend` and sum(t^2), built once."""
    t = np.linspace(-1.0, 1.0, n)[:, None]
    return t, np.sum(t * t)


def band_rms(x: np.ndarray, rate_hz: float, band_hz: tuple[float, float]) -> np.ndarray | float:
    """RMS displacement of ``x`` (..., N, D) in ``band_hz`` (inclusive), summed over the D
    axes; same unit as ``x``, shape (...). Detrended and Hann-tapered along N."""
    return bands_rms(x, rate_hz, (band_hz,))[0]


def bands_rms(
    x: np.ndarray, rate_hz: float, bands_hz: tuple[tuple[float, float], ...]
) -> list[np.ndarray | float]:
    """:func:`band_rms` of ``x`` in each of ``bands_hz``, from one FFT."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    n = x.shape[-2]
    window, _, _, window_power = _taper(n, rate_hz)
    spectrum = np.fft.rfft(detrend(x) * window, axis=-2)
    out = []
    for low, high in bands_hz:
        in_band, weight = _band(n, rate_hz, low, high)
        power = np.sum(weight * np.abs(spectrum[..., in_band, :]) ** 2, axis=(-2, -1))
        rms = np.sqrt(power / (n * window_power))
        out.append(float(rms) if rms.ndim == 0 else rms)
    return out


@functools.cache
def _taper(n: int, rate_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """For N samples at ``rate_hz``: the Hann taper (N, 1), the rFFT frequencies, the
    one-sided spectrum's weights (1 at DC and Nyquist, else 2) and sum(taper^2)."""
    window = np.hanning(n)[:, None]
    freqs = np.fft.rfftfreq(n, 1.0 / rate_hz)
    weight = np.where((freqs == 0) | ((n % 2 == 0) & (freqs == freqs[-1])), 1.0, 2.0)
    return window, freqs, weight, float(np.sum(window**2))


@functools.cache
def _band(n: int, rate_hz: float, low: float, high: float) -> tuple[np.ndarray, np.ndarray]:
    """The rFFT bins of N samples at ``rate_hz`` in [low, high] Hz (a boolean mask) and
    their one-sided weights (bins, 1), built once."""
    _, freqs, weight, _ = _taper(n, rate_hz)
    in_band = (freqs >= low) & (freqs <= high)
    return in_band, weight[in_band, None]


def tremor_energy(x: np.ndarray, rate_hz: float) -> float:
    """Tremor: RMS of ``x`` (N, 3) in 8-12 Hz."""
    return band_rms(x, rate_hz, TREMOR_BAND_HZ)


def noise_energy(x: np.ndarray, rate_hz: float) -> float:
    """Noise: RMS of ``x`` (N, 3) from 13 Hz to Nyquist (13-15 Hz at 30 Hz sampling)."""
    return band_rms(x, rate_hz, NOISE_BAND_HZ)


def tremor_and_noise(x: np.ndarray, rate_hz: float) -> tuple[float, float]:
    """(:func:`tremor_energy`, :func:`noise_energy`) of ``x`` (N, 3), from one FFT."""
    tremor, noise = bands_rms(x, rate_hz, (TREMOR_BAND_HZ, NOISE_BAND_HZ))
    return tremor, noise


def approximate_entropy(x: np.ndarray, m: int = 2, r_factor: float = 0.2) -> float:
    """Approximate entropy (Pincus 1991) of a 1-D series ``x`` (N,).

    Embedding dimension ``m``, tolerance r = ``r_factor`` * std(x), Chebyshev distance,
    self-matches counted (the original definition). Lower is more regular. Two templates of
    length k match when every pair of their samples is within r, so the match matrices of
    orders m and m + 1 are ANDs of shifted copies of one |x_i - x_j| <= r matrix, built in
    row blocks (memory O(512 N)).
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    if n <= m + 1:
        raise ValueError(f"approximate entropy needs more than {m + 1} samples, got {n}")
    r = r_factor * np.std(x)
    counts = {order: np.zeros(n - order + 1) for order in (m, m + 1)}
    block = 512
    for start in range(0, n - m + 1, block):
        rows = x[start : start + block + m]
        close = np.abs(rows[:, None] - x[None, :]) <= r  # (rows, N)
        for order, count in counts.items():
            templates = n - order + 1
            size = min(block, templates - start)
            if size <= 0:
                continue
            match = close[:size, :templates].copy()
            for k in range(1, order):
                match &= close[k : k + size, k : k + templates]
            count[start : start + size] = match.sum(axis=1)
    phi = {order: float(np.mean(np.log(c / len(c)))) for order, c in counts.items()}
    return phi[m] - phi[m + 1]


def apen_3d(x: np.ndarray, m: int = 2, r_factor: float = 0.2) -> float:
    """Approximate entropy of a trajectory (N, 3): the mean over the three axes, each with its
    own tolerance r = ``r_factor`` * std of that axis."""
    x = np.asarray(x, dtype=float)
    return float(np.mean([approximate_entropy(x[:, k], m, r_factor) for k in range(x.shape[1])]))


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    """Root-mean-square Euclidean distance between trajectories ``a`` and ``b`` (N, 3)."""
    return float(np.sqrt(np.mean(np.sum((np.asarray(a) - np.asarray(b)) ** 2, axis=-1))))


def deviation(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Max and RMS of the per-sample Euclidean distance between ``a`` and ``b`` (N, 3); same
    unit as the inputs."""
    distance = np.linalg.norm(np.asarray(a) - np.asarray(b), axis=-1)
    return float(distance.max()), float(np.sqrt(np.mean(distance**2)))


def skill_enhancement(expert_before: float, expert_after: float) -> float:
    """Change of SkillNet's expert probability, in percentage points."""
    return 100.0 * (expert_after - expert_before)


def _speed(x: np.ndarray, rate_hz: float) -> np.ndarray:
    return np.linalg.norm(np.gradient(np.asarray(x, dtype=float), 1.0 / rate_hz, axis=0), axis=1)


def sparc(
    x: np.ndarray,
    rate_hz: float,
    cutoff_hz: float = 10.0,
    threshold: float = 0.05,
    pad_level: int = 4,
) -> float:
    """Spectral arc length of the speed profile of ``x`` (N, 3) (Balasubramanian et al. 2015).

    The speed's magnitude spectrum (zero-padded to 2^(ceil(log2 N) + ``pad_level``) points,
    normalised to its DC value) is cut at ``cutoff_hz`` and at the last frequency above
    ``threshold``; SPARC is minus the arc length of that curve with frequency scaled to
    [0, 1]. Dimensionless, <= 0; closer to 0 is smoother.
    """
    speed = _speed(x, rate_hz)
    n_fft = int(2 ** (np.ceil(np.log2(len(speed))) + pad_level))
    freqs = np.fft.rfftfreq(n_fft, 1.0 / rate_hz)
    magnitude = np.abs(np.fft.rfft(speed, n_fft))
    if magnitude[0] <= 0:
        return 0.0  # no motion: perfectly smooth
    magnitude = magnitude / magnitude[0]
    keep = np.flatnonzero((freqs <= cutoff_hz) & (magnitude >= threshold))
    last = keep[-1] if keep.size else 0
    freqs, magnitude = freqs[: last + 1], magnitude[: last + 1]
    steps = np.hypot(np.diff(freqs) / freqs[-1], np.diff(magnitude)) if last else np.zeros(0)
    return -float(np.sum(steps))


def ldlj(x: np.ndarray, rate_hz: float) -> float:
    """Log dimensionless jerk of ``x`` (N, 3) (Hogan & Sternad 2009, speed-normalised form):
    -ln(T^3 / v_peak^2 * integral |jerk|^2 dt). Closer to 0 is smoother."""
    dt = 1.0 / rate_hz
    x = np.asarray(x, dtype=float)
    velocity = np.gradient(x, dt, axis=0)
    jerk = np.gradient(np.gradient(velocity, dt, axis=0), dt, axis=0)
    duration = (len(x) - 1) * dt
    peak = float(np.max(np.linalg.norm(velocity, axis=1)))
    integral = float(np.sum(jerk**2) * dt)
    if peak <= 0 or integral <= 0:
        return 0.0
    return -float(np.log(duration**3 / peak**2 * integral))


def lowpass(x: np.ndarray, rate_hz: float, cutoff_hz: float, order: int = 4) -> np.ndarray:
    """Zero-phase low-pass of ``x`` (N, D): Butterworth magnitude response |H|^2 of ``order``
    applied forward and backward in the frequency domain (the result of a filtfilt), to the
    detrended signal with odd reflection at both ends; the trend is added back."""
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    trend = x - detrend(x)
    residual = x - trend
    padded = np.concatenate(
        [
            2 * residual[:1] - residual[n - 1 : 0 : -1],
            residual,
            2 * residual[-1:] - residual[-2::-1],
        ]
    )
    freqs = np.fft.rfftfreq(len(padded), 1.0 / rate_hz)
    response = 1.0 / (1.0 + (freqs / cutoff_hz) ** (2 * order))
    filtered = np.fft.irfft(np.fft.rfft(padded, axis=0) * response[:, None], len(padded), axis=0)
    return filtered[n - 1 : 2 * n - 1] + trend


def lowpass_at_deviation(
    x: np.ndarray, rate_hz: float, max_deviation: float, iterations: int = 40
) -> tuple[np.ndarray, float]:
    """The zero-phase :func:`lowpass` of ``x`` (N, 3) whose max deviation from ``x`` is
    ``max_deviation`` (same unit), by bisection on the cutoff (log scale, 0.1 Hz to
    Nyquist); returns the filtered signal and the cutoff, Hz."""
    low, high = 0.1, rate_hz / 2
    for _ in range(iterations):
        middle = np.sqrt(low * high)
        if deviation(lowpass(x, rate_hz, middle), x)[0] > max_deviation:
            low = middle
        else:
            high = middle
    return lowpass(x, rate_hz, high), float(high)


def path_distance(x: np.ndarray, path: np.ndarray, chunk: int = 512) -> np.ndarray:
    """Distance (N,) from each point of ``x`` (N, 3) to the nearest vertex of the densely
    sampled path ``path`` (M, 3); same unit. Squared distances by |a|^2 + |b|^2 - 2 a.b
    (one matrix product per chunk of ``chunk`` points), coordinates centred on the path."""
    path = np.asarray(path, dtype=float)
    centre = path.mean(axis=0)
    path = path - centre
    x = np.asarray(x, dtype=float) - centre
    path_norms = np.sum(path**2, axis=1)
    out = np.empty(len(x))
    for start in range(0, len(x), chunk):
        block = x[start : start + chunk]
        squared = np.sum(block**2, axis=1)[:, None] + path_norms[None, :] - 2 * block @ path.T
        out[start : start + chunk] = np.sqrt(np.maximum(squared.min(axis=1), 0.0))
    return out


#: positions are low-passed below the tremor band (8-12 Hz) before economy of motion and
#: SPARC: tremor does not learn, and at 30 Hz its speed would dominate both, Hz (6 Hz: an
#: assumption, below the band's lower edge with the filter's roll-off)
SMOOTHING_CUTOFF_HZ = 6.0


def path_length(x: np.ndarray) -> float:
    """Length of the polyline ``x`` (N, 3), same unit."""
    return float(np.sum(np.linalg.norm(np.diff(np.asarray(x, dtype=float), axis=0), axis=1)))


def economy_of_motion(
    tip: np.ndarray, target: np.ndarray, rate_hz: float, cutoff_hz: float = SMOOTHING_CUTOFF_HZ
) -> float:
    """Economy of motion: the tip's path length over the target's, both (N, 3) at ``rate_hz``
    (motion analysis' path length, normalised by what the task needs). The tip is low-passed
    at ``cutoff_hz`` (zero-phase, :func:`lowpass`) first. Dimensionless; 1 = no wasted
    motion, higher = more."""
    travelled = path_length(lowpass(tip, rate_hz, cutoff_hz))
    required = path_length(target)
    if required <= 0:
        raise ValueError("economy of motion needs a moving target (its path length is 0)")
    return travelled / required


def movement_sparc(
    x: np.ndarray, rate_hz: float, segment: int, cutoff_hz: float = SMOOTHING_CUTOFF_HZ
) -> float:
    """Smoothness of ``x`` (N, 3) at ``rate_hz`` as movements: low-passed at ``cutoff_hz``
    (zero-phase, below the tremor band), cut into back-to-back movements of ``segment``
    samples (one lap of a path; the whole of ``x`` if it is shorter), and the mean of their
    :func:`sparc` (SPARC is defined per discrete movement, Balasubramanian et al. 2015).
    Dimensionless, <= 0; closer to 0 is smoother."""
    smooth = lowpass(x, rate_hz, cutoff_hz)
    segment = max(1, min(int(segment), len(smooth)))
    starts = range(0, len(smooth) - segment + 1, segment)
    return float(np.mean([sparc(smooth[k : k + segment], rate_hz) for k in starts]))


def along_track_lag(
    tip: np.ndarray, target: np.ndarray, rate_hz: float, max_lag_s: float = 1.0
) -> float:
    """The delay (s) that best aligns the tip (N, 3) with the target (N, 3), both at
    ``rate_hz``: the tau in [-``max_lag_s``, ``max_lag_s``] that minimises the mean squared
    distance between tip(t) and target(t - tau) (target linearly interpolated in time),
    over the samples where both are defined. Positive: the tip lags; negative: it leads. On a
    1 ms grid (the coarse minimum on a 10 ms grid, refined around it)."""
    tip = np.asarray(tip, dtype=float)
    target = np.asarray(target, dtype=float)
    times = np.arange(len(tip)) / rate_hz
    margin = math.ceil(max_lag_s * rate_hz)
    if len(tip) <= 2 * margin + 2:
        raise ValueError(
            f"along-track lag needs more than {2 * margin + 2} samples, got {len(tip)}"
        )
    inner = slice(margin, len(tip) - margin)

    def cost(lags: np.ndarray) -> np.ndarray:
        shifted = times[inner][None, :] - lags[:, None]  # (L, n)
        moved = np.stack([np.interp(shifted, times, target[:, k]) for k in range(3)], axis=-1)
        return np.mean(np.sum((tip[inner][None] - moved) ** 2, axis=-1), axis=1)

    coarse = np.arange(-max_lag_s, max_lag_s + 1e-9, 0.01)
    best = coarse[int(np.argmin(cost(coarse)))]
    fine = np.arange(best - 0.01, best + 0.01 + 1e-9, 0.001)
    return round(float(fine[int(np.argmin(cost(fine)))]), 6)  # the 1 ms grid, without its ulps


def arrival_time(
    tip: np.ndarray, goal: np.ndarray, radius: float, rate_hz: float, after_s: float
) -> float | None:
    """The first time (s) at or after ``after_s`` at which the tip (N, 3) at ``rate_hz`` is
    within ``radius`` of ``goal`` (3,) (same unit); None if it never is."""
    tip = np.asarray(tip, dtype=float)
    first = max(0, math.ceil(after_s * rate_hz - 1e-9))
    near = np.linalg.norm(tip[first:] - np.asarray(goal), axis=1) <= radius
    if not near.any():
        return None
    return (first + int(np.argmax(near))) / rate_hz
