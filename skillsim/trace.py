"""The per-sample record of one trial and its headline figures."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np

from skillsim import metrics
from skillsim.scenario import PATH_POINTS

if TYPE_CHECKING:
    from skillsim.session import SessionConfig

MIN_SPECTRAL_SAMPLES = 30
#: the objective measures need at least this many samples (the lag search's +-1 s margins)
MIN_LAG_SAMPLES = 90


@dataclasses.dataclass
class Trace:
    """Per-sample record of a run (N samples at ``sample_dt``); SI units.

    Attributes:
        time: (N,) s. target: (N, 3) m, the target point. measured: (N, 3) m, the encoder.
        true: (N, 3) m, the true tip. intent: (N, 3) m, the hand's intended point.
        hand_force: (N, 3) N, hand on stylus at the sample. device_force: (N, 3) N, mean device
        force over the following sample period. joint_angles: (N, 3) rad, Phantom q1, q2, q3.
        peak_force_n: largest device force magnitude at any physics step, N.
        reference: (N, 3) m, the guidance reference Ĉ[t+1]; enhanced: (N, 3) m, C[t];
        novice_prob: (N,), SkillNet's novice probability, the impedance scale (the paper's ε);
        deviation: (N,) m, max |C - N| of the enhanced window. NaN where the policy gave no
        guidance.
        device_energy: (N,) J, net energy the device fed into the stylus over the sample.
    """

    config: SessionConfig
    time: np.ndarray
    target: np.ndarray
    measured: np.ndarray
    true: np.ndarray
    intent: np.ndarray
    hand_force: np.ndarray
    device_force: np.ndarray
    joint_angles: np.ndarray
    reference: np.ndarray
    enhanced: np.ndarray
    novice_prob: np.ndarray
    deviation: np.ndarray
    device_energy: np.ndarray
    peak_force_n: float = 0.0
    wall_seconds: float = 0.0

    def truncated(self, count: int) -> Trace:
        """The first ``count`` samples."""
        arrays = {
            f.name: getattr(self, f.name)[:count]
            for f in dataclasses.fields(self)
            if isinstance(getattr(self, f.name), np.ndarray)
        }
        return dataclasses.replace(self, **arrays)

    @property
    def rate_hz(self) -> float:
        """Sampling rate of the trace, Hz."""
        return 1.0 / self.config.sim.sample_dt


def summary(trace: Trace) -> dict[str, Any]:
    """The run's headline figures (mm at this edge; energies are band RMS in mm).
    ``tracking_rmse_mm`` is against the moving target point, ``path_rmse_mm`` against the
    closest point of the path (what a virtual fixture corrects). ``mean_novice_prob`` (also
    as ``mean_eps``, its name in 0.1, kept for one release) and
    ``max_deviation_mm`` are over the guided samples (None without guidance). A trace of an
    early stop may be short or empty: what it cannot give is None (tremor, noise and ApEn
    need more than ``MIN_SPECTRAL_SAMPLES`` samples)."""
    cfg = trace.config
    force = np.linalg.norm(trace.device_force, axis=1)
    guided = np.isfinite(trace.novice_prob)
    path = cfg.scenario.path_points(PATH_POINTS)
    count = len(trace.time)
    sim_seconds = count * cfg.sim.sample_dt
    spectral = count > MIN_SPECTRAL_SAMPLES
    mean_novice_prob = float(trace.novice_prob[guided].mean()) if guided.any() else None
    return {
        "scenario": cfg.scenario.name,
        "hand": cfg.hand_name,
        "guidance": cfg.guidance,
        "seed": cfg.seed,
        "sim_seconds": sim_seconds,
        "wall_seconds": trace.wall_seconds,
        "realtime_factor": sim_seconds / trace.wall_seconds if trace.wall_seconds > 0 else None,
        "samples": count,
        "tracking_rmse_mm": 1e3 * metrics.rmse(trace.measured, trace.target) if count else None,
        "path_rmse_mm": 1e3
        * float(np.sqrt(np.mean(metrics.path_distance(trace.measured, path) ** 2)))
        if count
        else None,
        "tremor_energy": 1e3 * metrics.tremor_energy(trace.measured, trace.rate_hz)
        if spectral
        else None,
        "noise_energy": 1e3 * metrics.noise_energy(trace.measured, trace.rate_hz)
        if spectral
        else None,
        "apen": metrics.apen_3d(trace.measured) if spectral else None,
        "mean_force_n": float(force.mean()) if force.size else 0.0,
        "peak_force_n": trace.peak_force_n,
        "guided_fraction": float(guided.mean()) if guided.size else 0.0,
        "mean_novice_prob": mean_novice_prob,
        "mean_eps": mean_novice_prob,  # the 0.1 name, kept for one release
        "max_deviation_mm": 1e3 * float(trace.deviation[guided].max()) if guided.any() else None,
        **objective(trace),
    }


def objective(trace: Trace) -> dict[str, float | None]:
    """The objective measures of motion (``skillsim.metrics``): ``economy_of_motion`` (tip
    path over target path, low-passed below the tremor band), ``sparc`` (smoothness per lap,
    the same low-pass), ``lag_ms`` (the along-track delay that best aligns tip and target,
    ms; positive: the tip lags) and ``task_time_s`` (a self-paced trial: when the tip comes
    within half the path's width of the path's end, s; None if paced or never). None where
    the trace is too short (``MIN_LAG_SAMPLES``) or the target does not move."""
    cfg, rate = trace.config, trace.rate_hz
    task = cfg.scenario
    figures: dict[str, float | None] = dict.fromkeys(
        ("economy_of_motion", "sparc", "lag_ms", "task_time_s")
    )
    if task.self_paced:
        last_lap = task.timing.duration_s * (1 - 0.5 / task.timing.laps)
        figures["task_time_s"] = metrics.arrival_time(
            trace.measured, task.end_point, task.timing.width_m / 2, rate, last_lap
        )
    if len(trace.time) < MIN_LAG_SAMPLES or metrics.path_length(trace.target) <= 0:
        return figures
    figures["economy_of_motion"] = metrics.economy_of_motion(trace.measured, trace.target, rate)
    lap = round(task.timing.duration_s / task.timing.laps * rate)
    figures["sparc"] = metrics.movement_sparc(trace.measured, rate, lap)
    figures["lag_ms"] = 1e3 * metrics.along_track_lag(trace.measured, trace.target, rate)
    return figures
