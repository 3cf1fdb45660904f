"""Rerun recordings of a run (headless, to ``.rrd``). Only this module imports rerun.

Entity paths (SI units in the 3-D view; plots in mm and N, say so in their names):

    world/target/path            static line strip: the scenario's path
    world/target/point           the moving target point
    world/stylus/measured        encoder reading (point) and, under .../trajectory, the whole path
    world/stylus/true            true tip (point) and its whole path
    world/hand/intent            the hand's intended point
    world/force/device, .../hand arrows at the tip, 1 cm per N
    world/arm/<body>             the Phantom's links: static geometry, one transform per sample
    world/guidance/enhanced      a guided run's enhanced point C[t] (guided samples only)
    world/guidance/reference     the guidance reference Ĉ[t+1] (guided samples only)
    plots/tracking_error_mm      |measured - target|
    plots/force_n                device and hand force magnitudes
    plots/novice_prob            SkillNet's novice probability ε (guided samples only)
    plots/deviation_mm           max |C - N| of the enhanced window (guided samples only)
    plots/joint_angles_deg       q1, q2, q3
    config                       the resolved config (JSON)

The timeline is ``sim_time``. A course's recording (:func:`record_course`, one per group
and learner) has the timeline ``trial`` (the learner's trials in order):

    course/tracking_rmse_mm      the trial's tracking RMSE (unguided tests and guided practice)
    course/expert_prob           SkillNet's P(expert) of the trial
    course/model_damping_ns_m    the internal model's damping, and the curl field it expects
    course/variability_mm        the wander and submovement amplitudes
    course/gain                  the policy's gain (0 in the unguided tests)
    course/block                 the block, its policy and the scenario
    config                       the group, the learner and the resolved protocol (JSON)
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from skillsim.device import Device, DeviceConfig
from skillsim.outputs import write_bytes
from skillsim.resources import scene_path
from skillsim.scenario import PATH_OUTLINE_POINTS
from skillsim.trace import Trace

ARROW_M_PER_N = 0.01
#: one colour per thing shown (RGB), in the 3-D view and the plots
PALETTE = {
    "target": [90, 200, 90],
    "measured": [230, 80, 60],
    "true": [240, 200, 60],
    "hand": [80, 140, 240],
    "enhanced": [60, 220, 220],
    "reference": [250, 250, 250],
    "device": [230, 60, 200],
}
MOVING_BODIES = ("turret", "upper_arm", "coupler", "forearm", "stylus")


def blueprint() -> rrb.Blueprint:
    """Default layout: the 3-D scene beside five plots."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="world", name="Phantom and trainee"),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="plots/tracking_error_mm", name="Tracking error (mm)"),
                rrb.TimeSeriesView(origin="plots/force_n", name="Force (N)"),
                rrb.TimeSeriesView(origin="plots/novice_prob", name="Novice probability (eps)"),
                rrb.TimeSeriesView(origin="plots/deviation_mm", name="max |C - N| (mm)"),
                rrb.TimeSeriesView(origin="plots/joint_angles_deg", name="Joint angles (deg)"),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def _log_geometry(rec: rr.RecordingStream, model: mujoco.MjModel) -> None:
    """Static visual geometry of every body, in body coordinates, under world/arm/<body>."""
    for g in range(model.ngeom):
        geom = model.geom(g)
        if model.geom_group[g] != 2:
            continue
        body_id = model.geom_bodyid[g]
        body = model.body(body_id).name if body_id > 0 else "base"
        entity = f"world/arm/{body}/{geom.name}"
        rgba = (255 * geom.rgba).astype(np.uint8)
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, geom.quat)
        axis = rot.reshape(3, 3)[:, 2]
        kind = mujoco.mjtGeom(model.geom_type[g])
        if kind in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
            half = geom.size[1] * axis
            strip = [geom.pos - half, geom.pos + half]
            rec.log(
                entity,
                rr.LineStrips3D([strip], radii=[geom.size[0]], colors=[rgba]),
                static=True,
            )
        elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            rec.log(
                entity, rr.Points3D([geom.pos], radii=[geom.size[0]], colors=[rgba]), static=True
            )
        elif kind == mujoco.mjtGeom.mjGEOM_BOX:
            quat = np.roll(geom.quat, -1)  # MuJoCo wxyz -> Rerun xyzw
            rec.log(
                entity,
                rr.Boxes3D(
                    centers=[geom.pos],
                    half_sizes=[geom.size],
                    quaternions=[rr.Quaternion(xyzw=quat)],
                    colors=[rgba],
                    fill_mode="solid",
                ),
                static=True,
            )


def _body_poses(joint_angles: np.ndarray) -> tuple[mujoco.MjModel, dict[str, np.ndarray]]:
    """World poses (N, 7: xyz + quaternion xyzw) of the moving bodies for each sample."""
    model = mujoco.MjModel.from_xml_path(str(scene_path()))  # the arm on its base plate
    data = mujoco.MjData(model)
    device = Device(model, data, DeviceConfig(), np.random.default_rng(0))
    poses = {b: np.zeros((len(joint_angles), 7)) for b in MOVING_BODIES}
    ids = {b: model.body(b).id for b in MOVING_BODIES}
    for i, q in enumerate(joint_angles):
        device.set_joint_angles(q)
        for b, body_id in ids.items():
            poses[b][i, :3] = data.xpos[body_id]
            poses[b][i, 3:] = np.roll(data.xquat[body_id], -1)
    return model, poses


def record_windows(
    windows: dict[str, np.ndarray], rate_hz: float, path: Path, config: dict[str, Any]
) -> None:
    """Write named windows (T, 3) m (e.g. N, C and the low-pass reference of one transfer) as a
    Rerun recording: a 3-D line strip each and their x, y, z in mm over time."""
    colors = [PALETTE[name] for name in ("measured", "enhanced", "true", "target")]
    rec, stream = _recording("skillsim-transfer")
    rec.log("config", rr.TextDocument(json.dumps(config, indent=2)), static=True)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for k, (name, window) in enumerate(windows.items()):
        color = colors[k % len(colors)]
        rec.log(
            f"world/{name}",
            rr.LineStrips3D([window], radii=[0.0002], colors=[color]),
            static=True,
        )
        times = rr.TimeColumn("sim_time", duration=np.arange(len(window)) / rate_hz)
        entity = f"plots/{name}_mm"
        rec.log(entity, rr.SeriesLines(names=["x", "y", "z"]), static=True)
        rec.send_columns(entity, indexes=[times], columns=rr.Scalars.columns(scalars=1e3 * window))
    _save(rec, stream, path)


def record_course(rows: list[dict[str, Any]], path: Path, config: dict[str, Any]) -> None:
    """Write one learner's course (its rows of ``trials.csv``) as a Rerun recording on the
    timeline ``trial``: the learning curves and the learner's state."""
    rec, stream = _recording("skillsim-course")
    rec.log("config", rr.TextDocument(json.dumps(config, indent=2)), static=True)
    times = rr.TimeColumn("trial", sequence=[row["step"] for row in rows])
    for name, keys in (
        ("tracking_rmse_mm", ("tracking_rmse_mm",)),
        ("expert_prob", ("expert_prob",)),
        ("model_damping_ns_m", ("model_damping_ns_m", "model_curl_ns_m")),
        ("variability_mm", ("wander_amp_mm", "jerk_amp_mm")),
        ("gain", ("gain",)),
    ):
        _log_series(rec, f"course/{name}", times, _column(rows, keys), list(keys))
    blocks = [f"{row['block']} · {row['policy']} · {row['scenario']}" for row in rows]
    rec.send_columns("course/block", indexes=[times], columns=rr.TextLog.columns(text=blocks))
    _save(rec, stream, path)


def _column(rows: list[dict[str, Any]], keys: tuple[str, ...]) -> np.ndarray:
    """The values of ``keys`` in ``rows`` as (rows, keys) floats, NaN where None."""
    return np.array([[np.nan if r[k] is None else r[k] for k in keys] for r in rows], float)


def record(trace: Trace, path: Path, config: dict[str, Any]) -> None:
    """Write ``trace`` as a Rerun recording to ``path`` (atomically) with the resolved
    ``config`` embedded as a text document."""
    rec, stream = _recording("skillsim", blueprint())
    _log_trace(rec, trace, config)
    _save(rec, stream, path)


def _recording(
    application_id: str, default_blueprint: rrb.Blueprint | None = None
) -> tuple[rr.RecordingStream, rr.BinaryStream]:
    """A recording that logs into memory. Rerun's own file sink is not used: on a full disk
    it only logs the error and its flush never returns, so the bytes are written by
    :func:`skillsim.outputs.write_bytes`, which reports such errors."""
    rec = rr.RecordingStream(application_id)
    stream = rec.binary_stream()
    if default_blueprint is not None:
        rec.send_blueprint(default_blueprint, make_active=False, make_default=True)
    return rec, stream


def _save(rec: rr.RecordingStream, stream: rr.BinaryStream, path: Path) -> None:
    """Write everything logged to ``rec`` as one ``.rrd`` file at ``path``."""
    data = stream.read(flush=True) or b""
    rec.disconnect()
    write_bytes(path, data)


def _log_trace(rec: rr.RecordingStream, trace: Trace, config: dict[str, Any]) -> None:
    """Every entity family of a trial's recording (the module docstring's table)."""
    times = rr.TimeColumn("sim_time", duration=trace.time)
    rec.log(
        "config",
        rr.TextDocument(json.dumps(config, indent=2), media_type="text/plain"),
        static=True,
    )
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    _log_target(rec, trace, times)
    _log_stylus(rec, trace, times)
    _log_guidance(rec, trace)
    _log_forces(rec, trace, times)
    _log_arm(rec, trace, times)
    _log_plots(rec, trace, times)


def _log_points(
    rec: rr.RecordingStream,
    entity: str,
    times: rr.TimeColumn,
    positions: np.ndarray,
    color: list[int],
    radius: float,
) -> None:
    """A moving point: its style once, its positions (N, 3) m as a column."""
    rec.log(entity, rr.Points3D.from_fields(radii=[radius], colors=[color]), static=True)
    rec.send_columns(entity, indexes=[times], columns=rr.Points3D.columns(positions=positions))


def _log_series(
    rec: rr.RecordingStream,
    entity: str,
    times: rr.TimeColumn,
    values: np.ndarray,
    names: list[str],
) -> None:
    """Plotted lines: their names once, the values (N, lines) as a column."""
    rec.log(entity, rr.SeriesLines(names=names), static=True)
    rec.send_columns(entity, indexes=[times], columns=rr.Scalars.columns(scalars=values))


def _log_target(rec: rr.RecordingStream, trace: Trace, times: rr.TimeColumn) -> None:
    outline = trace.config.scenario.path_points(PATH_OUTLINE_POINTS)
    rec.log(
        "world/target/path",
        rr.LineStrips3D([outline], radii=[0.0006], colors=[PALETTE["target"]]),
        static=True,
    )
    _log_points(rec, "world/target/point", times, trace.target, PALETTE["target"], 0.002)


def _log_stylus(rec: rr.RecordingStream, trace: Trace, times: rr.TimeColumn) -> None:
    for name, positions, radius in (
        ("measured", trace.measured, 0.0015),
        ("true", trace.true, 0.0012),
    ):
        _log_points(rec, f"world/stylus/{name}", times, positions, PALETTE[name], radius)
        rec.log(
            f"world/stylus/{name}/trajectory",
            rr.LineStrips3D([positions], radii=[0.0003], colors=[PALETTE[name]]),
            static=True,
        )
    _log_points(rec, "world/hand/intent", times, trace.intent, PALETTE["hand"], 0.0012)


def _log_guidance(rec: rr.RecordingStream, trace: Trace) -> None:
    """C[t], Ĉ[t+1], ε and the deviation at the guided samples (nothing for an unguided run)."""
    guided = np.isfinite(trace.novice_prob)
    if not guided.any():
        return
    times = rr.TimeColumn("sim_time", duration=trace.time[guided])
    for name, positions in (("enhanced", trace.enhanced), ("reference", trace.reference)):
        entity = f"world/guidance/{name}"
        _log_points(rec, entity, times, positions[guided], PALETTE[name], 0.0012)
    novice = trace.novice_prob[guided, None]
    _log_series(rec, "plots/novice_prob", times, novice, ["novice probability (eps)"])
    deviation = 1e3 * trace.deviation[guided, None]
    _log_series(rec, "plots/deviation_mm", times, deviation, ["max |C - N|"])


def _log_forces(rec: rr.RecordingStream, trace: Trace, times: rr.TimeColumn) -> None:
    for name, force in (("device", trace.device_force), ("hand", trace.hand_force)):
        entity = f"world/force/{name}"
        style = rr.Arrows3D.from_fields(colors=[PALETTE[name]], radii=[0.0008])
        rec.log(entity, style, static=True)
        rec.send_columns(
            entity,
            indexes=[times],
            columns=rr.Arrows3D.columns(origins=trace.true, vectors=ARROW_M_PER_N * force),
        )


def _log_arm(rec: rr.RecordingStream, trace: Trace, times: rr.TimeColumn) -> None:
    model, poses = _body_poses(trace.joint_angles)
    _log_geometry(rec, model)
    for body, pose in poses.items():
        rec.send_columns(
            f"world/arm/{body}",
            indexes=[times],
            columns=rr.Transform3D.columns(translation=pose[:, :3], quaternion=pose[:, 3:]),
        )


def _log_plots(rec: rr.RecordingStream, trace: Trace, times: rr.TimeColumn) -> None:
    error_mm = 1e3 * np.linalg.norm(trace.measured - trace.target, axis=1)[:, None]
    _log_series(rec, "plots/tracking_error_mm", times, error_mm, ["tracking error"])
    forces = np.stack(
        [np.linalg.norm(trace.device_force, axis=1), np.linalg.norm(trace.hand_force, axis=1)],
        axis=1,
    )
    _log_series(rec, "plots/force_n", times, forces, ["device", "hand"])
    angles = np.degrees(trace.joint_angles)
    _log_series(rec, "plots/joint_angles_deg", times, angles, ["q1", "q2", "q3"])
