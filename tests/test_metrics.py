"""Metrics: band energies land in their band, the taper keeps the path out, ApEn by definition."""

from __future__ import annotations

import math

import numpy as np
import pytest

from skillsim import metrics, scenario


def sine(freq: float, rms: float, n: int = 600, rate: float = 30.0) -> np.ndarray:
    t = np.arange(n) / rate
    return np.stack([rms * math.sqrt(2) * np.sin(2 * np.pi * freq * t), 0 * t, 0 * t], axis=1)


@pytest.mark.parametrize("freq", [8.5, 10.0, 11.5])
def test_tremor_band_reads_the_rms_of_a_sinusoid_inside_it(freq):
    x = sine(freq, 1e-4)
    assert metrics.tremor_energy(x, 30.0) == pytest.approx(1e-4, rel=0.05)
    assert metrics.noise_energy(x, 30.0) < 1e-6


def test_noise_band_reads_a_sinusoid_above_13_hz():
    x = sine(14.0, 2e-5)
    assert metrics.noise_energy(x, 30.0) == pytest.approx(2e-5, rel=0.05)
    assert metrics.tremor_energy(x, 30.0) < 1e-6


def test_detrend_and_taper_keep_the_path_out_of_the_tremor_band():
    task = scenario.load("squiggly")
    t = np.arange(600) / 30.0 + 7.0  # a window in the middle of a lap, path moving
    path = task.target(t)
    tremor = sine(10.0, 5e-5)
    assert metrics.tremor_energy(path, 30.0) < 0.1 * metrics.tremor_energy(path + tremor, 30.0)


def apen_by_definition(x: np.ndarray, m: int, r: float) -> float:
    """Pincus' definition written out with loops (test oracle)."""
    n = len(x)

    def phi(k: int) -> float:
        templates = [x[i : i + k] for i in range(n - k + 1)]
        total = 0.0
        for a in templates:
            count = sum(max(abs(a - b)) <= r for b in templates)
            total += math.log(count / len(templates))
        return total / len(templates)

    return phi(m) - phi(m + 1)


@pytest.mark.parametrize("kind", ["random", "sine", "sine_plus_noise"])
def test_apen_matches_the_definition(kind):
    rng = np.random.default_rng(0)
    t = np.arange(300)
    x = {
        "random": rng.standard_normal(300),
        "sine": np.sin(0.3 * t),
        "sine_plus_noise": np.sin(0.3 * t) + 0.1 * rng.standard_normal(300),
    }[kind]
    expected = apen_by_definition(x, 2, 0.2 * np.std(x))
    assert metrics.approximate_entropy(x) == pytest.approx(expected, abs=1e-12)


def test_apen_orders_regular_below_random():
    rng = np.random.default_rng(1)
    assert metrics.approximate_entropy(np.sin(0.2 * np.arange(600))) < metrics.approximate_entropy(
        rng.standard_normal(600)
    )


def test_rmse_is_the_mean_euclidean_distance():
    a = np.zeros((4, 3))
    b = np.tile([3.0, 4.0, 0.0], (4, 1))
    assert metrics.rmse(a, b) == pytest.approx(5.0)


antropy = pytest.importorskip("antropy")


@pytest.mark.parametrize(
    "signal",
    [
        np.random.default_rng(0).standard_normal(600),
        np.sin(np.linspace(0, 20 * np.pi, 600))
        + 0.1 * np.random.default_rng(1).standard_normal(600),
        np.cumsum(np.random.default_rng(2).standard_normal(400)),
        np.tile([0.0, 1.0, 0.5], 150),
    ],
    ids=["white", "noisy-sine", "random-walk", "periodic"],
)
def test_apen_agrees_with_antropy(signal):
    expected = antropy.app_entropy(signal, order=2, metric="chebyshev")
    assert metrics.approximate_entropy(signal) == pytest.approx(expected, abs=1e-9)


def minimum_jerk_reach(n: int = 300, rate: float = 30.0, length: float = 0.1) -> np.ndarray:
    tau = np.linspace(0.0, 1.0, n)
    s = length * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
    return np.stack([s, 0.3 * s, 0 * s], axis=1)


def test_sparc_and_ldlj_rank_minimum_jerk_smoother_than_with_tremor():
    smooth = minimum_jerk_reach()
    shaky = smooth + sine(10.0, 2e-4, n=len(smooth))
    for measure in (metrics.sparc, metrics.ldlj):
        assert measure(smooth, 30.0) > measure(shaky, 30.0), measure.__name__
    assert metrics.sparc(smooth, 30.0) == pytest.approx(-1.4, abs=0.2)  # a single reach


def test_deviation_is_max_and_rms_of_the_distance():
    a = np.zeros((4, 3))
    b = np.array([[3e-3, 4e-3, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0]])
    assert metrics.deviation(a, b) == pytest.approx((5e-3, 2.5e-3))
    assert metrics.skill_enhancement(0.1, 0.35) == pytest.approx(25.0)


def test_lowpass_is_zero_phase_and_removes_the_tremor_band():
    slow = sine(0.5, 5e-3)
    shaky = slow + sine(10.0, 1e-4)
    filtered = metrics.lowpass(shaky, 30.0, 3.0)
    assert metrics.tremor_energy(filtered, 30.0) < 0.02 * metrics.tremor_energy(shaky, 30.0)
    assert metrics.rmse(filtered[50:-50], slow[50:-50]) < 2e-5  # no lag on the slow part
    matched, cutoff = metrics.lowpass_at_deviation(shaky, 30.0, 1e-4)
    assert metrics.deviation(matched, shaky)[0] == pytest.approx(1e-4, rel=1e-3)
    assert 0.1 < cutoff < 15.0


# --- objective measures of motion (issue 21) ------------------------------------------------


def test_economy_of_motion_is_one_on_the_target_and_the_arc_ratio_of_a_known_wiggle():
    rate, v, amp, freq = 30.0, 0.02, 0.006, 0.5
    t = np.arange(0, 20, 1 / rate)
    target = np.stack([v * t, 0 * t, 0 * t], axis=1)
    assert metrics.economy_of_motion(target, target, rate) == pytest.approx(1.0, abs=1e-9)
    wiggle = target + np.stack([0 * t, amp * np.sin(2 * np.pi * freq * t), 0 * t], axis=1)
    dense = np.linspace(0, t[-1], 200001)
    speed = np.hypot(v, 2 * np.pi * freq * amp * np.cos(2 * np.pi * freq * dense))
    expected = np.trapezoid(speed, dense) / (v * t[-1])  # the arc length, integrated finely
    assert expected > 1.1  # the wiggle wastes a tenth of the motion: a real test
    got = metrics.economy_of_motion(wiggle, target, rate)
    assert got == pytest.approx(expected, rel=2e-3)


def test_economy_of_motion_ignores_tremor_above_the_cutoff():
    rate = 30.0
    t = np.arange(0, 20, 1 / rate)
    target = np.stack([0.02 * t, 0 * t, 0 * t], axis=1)
    tremor = target + 5e-4 * np.stack([0 * t, np.sin(2 * np.pi * 10 * t), 0 * t], axis=1)
    assert metrics.path_length(tremor) > 1.3 * metrics.path_length(target)  # raw: inflated
    assert metrics.economy_of_motion(tremor, target, rate) == pytest.approx(1.0, abs=2e-3)


def test_sparc_of_a_gaussian_speed_profile_is_its_spectral_arc_length():
    from scipy import integrate, special

    rate, sigma = 100.0, 0.3
    t = np.arange(-3, 3, 1 / rate)
    along = 0.05 * (1 + special.erf(t / (sigma * np.sqrt(2)))) / 2  # speed: a Gaussian pulse
    x = np.stack([along, 0 * t, 0 * t], axis=1)
    # |V(f)| / V(0) = exp(-2 pi^2 sigma^2 f^2), cut where it falls to 0.05 (below 10 Hz)
    cut = math.sqrt(math.log(20) / (2 * math.pi**2 * sigma**2))

    def slope(f):
        return -4 * math.pi**2 * sigma**2 * f * math.exp(-2 * math.pi**2 * sigma**2 * f**2)

    arc, _ = integrate.quad(lambda f: math.sqrt((1 / cut) ** 2 + slope(f) ** 2), 0, cut)
    assert metrics.sparc(x, rate) == pytest.approx(-arc, rel=5e-3)
    assert metrics.movement_sparc(x, rate, len(x)) == pytest.approx(-arc, rel=5e-3)


def test_movement_sparc_is_the_mean_over_laps_and_sees_submovements():
    rate, lap = 30.0, 60
    s = np.linspace(0, 1, lap)
    reach = 0.1 * (10 * s**3 - 15 * s**4 + 6 * s**5)  # one minimum-jerk reach
    smooth = np.stack(
        [np.concatenate([reach, reach[::-1]]), np.zeros(2 * lap), np.zeros(2 * lap)], 1
    )
    one = metrics.movement_sparc(smooth[:lap], rate, lap)
    # the low-pass runs over the whole trace before it is cut: the laps agree to its edges
    assert metrics.movement_sparc(smooth, rate, lap) == pytest.approx(one, rel=1e-4)
    rng = np.random.default_rng(0)
    jerky = smooth + metrics.lowpass(rng.normal(0, 2e-3, smooth.shape), rate, 3.0)
    assert metrics.movement_sparc(jerky, rate, lap) < one - 0.1


@pytest.mark.parametrize("delay_s", [0.123, -0.05, 0.0])
def test_along_track_lag_finds_a_known_delay(delay_s):
    rate = 30.0
    t = np.arange(0, 20, 1 / rate)

    def path(times):
        return np.stack(
            [0.05 * np.sin(0.7 * times), 0.03 * np.sin(1.3 * times + 0.4), 0 * times], 1
        )

    lag = metrics.along_track_lag(path(t - delay_s), path(t), rate)
    assert lag == pytest.approx(delay_s, abs=1.5e-3)


def test_arrival_time_is_the_first_sample_within_the_radius_after_the_start():
    x = np.stack([np.linspace(0, 1, 31), np.zeros(31), np.zeros(31)], 1)  # 1 m in 1 s
    assert metrics.arrival_time(x, np.array([1.0, 0, 0]), 0.1, 30.0, 0.0) == pytest.approx(0.9)
    assert metrics.arrival_time(x, np.array([0.0, 0, 0]), 0.01, 30.0, 0.5) is None
