"""Trials, windows, augmentation, window assessment and the JIGSAWS reader (no simulator here).

A trial is one recording of one subject: positions (T, 3) in metres at 30 Hz with a skill
label. SkillNet sees windows of 600 samples (20 s) cut by a sliding window; augmentation
permutes the x, y, z axes (all 3! = 6 orders) and optionally rotates the frame.

Splits are always by subject (or, for JIGSAWS LOSO, by repetition): windows of one trial are
never on both sides of a split.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from skillsim.config import SkillsimError
from skillsim.skillnet.model import EXPERT, NOVICE, SkillNet, expert_scores

AXIS_PERMUTATIONS: tuple[tuple[int, int, int], ...] = tuple(itertools.permutations(range(3)))

#: JIGSAWS kinematics: 76 columns; 1-19 master left, 20-38 master right, 39-57 slave left,
#: 58-76 slave right; each block xyz(3), rotation(9), linear velocity(3), angular velocity(3),
#: gripper(1). Default: the master right tool tip position, columns 20-22 (one-based).
JIGSAWS_COLUMNS = 76
#: positions (m) further than this from the device on any axis are rejected (the Phantom's
#: workspace is 0.38 m across, so a file in mm lands far outside)
MAX_POSITION_M = 1.0
#: the fastest step between two samples that is accepted, m/s (an assumption well above any
#: hand motion; a file at the wrong rate or a glitch exceeds it)
MAX_SPEED_M_S = 10.0
JIGSAWS_DEFAULT_XYZ = (20, 21, 22)
JIGSAWS_SKILLS = {"E": EXPERT, "N": NOVICE}  # intermediates ("I") are dropped


class DataError(SkillsimError):
    """A malformed data file or an unusable data set; the message names the file and line."""


@dataclasses.dataclass(frozen=True)
class Trial:
    """One recording: ``positions`` (T, 3) m at ``rate_hz``; ``label`` EXPERT or NOVICE; a
    graded subject's novice ``weights`` (learnable, fixed traits; ``skillsim.cohort``)."""

    positions: np.ndarray
    label: int
    subject: str
    task: str
    name: str
    repetition: int = 1  # JIGSAWS supertrial (1-5); synthetic: trial index within the subject
    rate_hz: float = 30.0
    weights: tuple[float, float] | None = None


def check_positions(
    positions: np.ndarray, window: int, source: str, rate_hz: float = 30.0
) -> np.ndarray:
    """Validate a (T, 3) position array (m, sampled at ``rate_hz``) long enough for one
    window and physically possible (within ``MAX_POSITION_M`` of the device on every axis,
    never faster than ``MAX_SPEED_M_S``); returns float64."""
    positions = np.asarray(positions)
    if positions.ndim != 2 or positions.shape[1] != 3:
        raise DataError(f"{source}: expected T x 3 positions (x, y, z in m), got {positions.shape}")
    if not np.issubdtype(positions.dtype, np.number):
        raise DataError(f"{source}: expected numbers, got {positions.dtype}")
    positions = positions.astype(float)
    if not np.isfinite(positions).all():
        row = int(np.argmin(np.isfinite(positions).all(axis=1)))
        raise DataError(f"{source}: row {row + 1} is not finite (NaN or inf)")
    far = np.abs(positions) > MAX_POSITION_M
    if far.any():
        row = int(np.argmax(far.any(axis=1)))
        raise DataError(
            f"{source}: row {row + 1} is {positions[row].tolist()} m, outside the "
            f"±{MAX_POSITION_M:g} m around the device that positions in m can take"
        )
    speed = np.linalg.norm(np.diff(positions, axis=0), axis=1) * rate_hz
    if (speed > MAX_SPEED_M_S).any():
        row = int(np.argmax(speed > MAX_SPEED_M_S))
        raise DataError(
            f"{source}: rows {row + 1} to {row + 2} move {speed[row]:.3g} m/s; a hand on the "
            f"device moves at most {MAX_SPEED_M_S:g} m/s (positions in m at {rate_hz:g} Hz?)"
        )
    if positions.shape[0] < window:
        raise DataError(
            f"{source}: {positions.shape[0]} samples; expected at least {window} "
            f"({window / 30:.0f} s at 30 Hz)"
        )
    return positions


def sliding_windows(positions: np.ndarray, window: int, stride: int = 30) -> np.ndarray:
    """Windows (W, 3, window) of ``positions`` (T, 3), starting every ``stride`` samples; a
    contiguous copy."""
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}")
    view = np.lib.stride_tricks.sliding_window_view(positions, window, axis=0)  # (T-w+1, 3, w)
    return np.ascontiguousarray(view[::stride])


@dataclasses.dataclass
class WindowSet:
    """Windows of many trials: ``x`` (W, 3, N) float32 m, ``y`` (W,) labels, and for each
    window the index of its trial in ``trials`` and of its subject in ``subjects``."""

    x: np.ndarray
    y: np.ndarray
    trial: np.ndarray
    subject: np.ndarray
    subjects: list[str]


def windows_of(trials: Sequence[Trial], window: int, stride: int = 30) -> WindowSet:
    """Cut every trial into sliding windows."""
    subjects = sorted({t.subject for t in trials})
    index = {s: i for i, s in enumerate(subjects)}
    parts, labels, trial_ids, subject_ids = [], [], [], []
    for k, trial in enumerate(trials):
        if len(trial.positions) < window:
            raise DataError(
                f"trial {trial.name}: {len(trial.positions)} samples; every trial needs at least "
                f"{window} ({window / trial.rate_hz:.0f} s)"
            )
        w = sliding_windows(trial.positions, window, stride)
        parts.append(w.astype(np.float32))
        labels.append(np.full(len(w), trial.label))
        trial_ids.append(np.full(len(w), k))
        subject_ids.append(np.full(len(w), index[trial.subject]))
    if not parts:
        raise DataError("no trial is long enough for one window")
    return WindowSet(
        x=np.concatenate(parts),
        y=np.concatenate(labels),
        trial=np.concatenate(trial_ids),
        subject=np.concatenate(subject_ids),
        subjects=subjects,
    )


def permute_axes(x: np.ndarray) -> np.ndarray:
    """All 6 axis orders of windows ``x`` (B, 3, N): returns (6, B, 3, N)."""
    return np.stack([x[:, list(p), :] for p in AXIS_PERMUTATIONS])


def random_rotations(rng: np.random.Generator, count: int) -> np.ndarray:
    """``count`` rotation matrices (count, 3, 3), uniform on SO(3) (QR of Gaussians)."""
    q, r = np.linalg.qr(rng.standard_normal((count, 3, 3)))
    q = q * np.sign(np.diagonal(r, axis1=1, axis2=2))[:, None, :]
    flip = np.linalg.det(q) < 0
    q[flip, :, 0] *= -1
    return q


# --- JIGSAWS -----------------------------------------------------------------------------------


def _read_meta(path: Path) -> dict[str, tuple[int | None, int]]:
    """Trial name -> (label or None for intermediates, line number) from the meta file."""
    labels: dict[str, tuple[int | None, int]] = {}
    for number, line in enumerate(path.read_text(errors="replace").splitlines(), start=1):
        fields = line.split()
        if not fields:
            continue
        if len(fields) < 2 or fields[1] not in ("N", "I", "E"):
            raise DataError(
                f"{path}:{number}: expected 'TRIAL SKILL GRS ...' with SKILL one of N, I, E"
            )
        if fields[0] in labels:
            raise DataError(f"{path}:{number}: trial {fields[0]!r} is listed twice")
        labels[fields[0]] = (JIGSAWS_SKILLS.get(fields[1]), number)
    return labels


def _read_kinematics(path: Path, columns: tuple[int, int, int]) -> np.ndarray:
    rows = []
    for number, line in enumerate(path.read_text(errors="replace").splitlines(), start=1):
        fields = line.split()
        if not fields:
            continue
        if len(fields) != JIGSAWS_COLUMNS:
            raise DataError(
                f"{path}:{number}: expected {JIGSAWS_COLUMNS} columns, got {len(fields)}"
            )
        try:
            values = [float(fields[c - 1]) for c in columns]
        except ValueError:
            raise DataError(f"{path}:{number}: non-numeric field") from None
        if not all(np.isfinite(values)):
            raise DataError(f"{path}:{number}: non-finite position (NaN or inf)")
        rows.append(values)
    if not rows:
        raise DataError(f"{path}: no kinematic samples")
    return np.array(rows)


def read_jigsaws_task(
    task_dir: Path, columns: tuple[int, int, int] = JIGSAWS_DEFAULT_XYZ
) -> list[Trial]:
    """Expert and novice trials of one JIGSAWS task folder (e.g. ``JIGSAWS/Suturing``).

    Reads ``meta_file_<Task>.txt`` for the skill labels (E and N kept, I dropped) and
    ``kinematics/AllGestures/<Task>_<User><Rep>.txt`` for the positions (``columns``,
    one-based). Malformed files raise :class:`DataError` naming the file and line.
    """
    metas = sorted(task_dir.glob("meta_file_*.txt"))
    if len(metas) != 1:
        raise DataError(f"{task_dir}: expected one meta_file_<Task>.txt, found {len(metas)}")
    labels = _read_meta(metas[0])
    kinematics = task_dir / "kinematics" / "AllGestures"
    files = {p.stem: p for p in sorted(kinematics.glob("*.txt"))}
    if not files:
        raise DataError(f"{kinematics}: no kinematics files")
    for name, (_, number) in labels.items():
        if name not in files:
            raise DataError(f"{metas[0]}:{number}: trial {name!r} has no kinematics file")
    trials = []
    for name, path in files.items():
        if name not in labels:
            raise DataError(f"{path}: trial {name!r} is not in {metas[0].name}")
        label = labels[name][0]
        if label is None:
            continue
        task, _, code = name.rpartition("_")
        if not task or len(code) < 2 or not code[0].isalpha() or not code[1:].isdigit():
            raise DataError(f"{path}: expected a name like Task_B001 (user letter, repetition)")
        trials.append(
            Trial(
                positions=_read_kinematics(path, columns),
                label=label,
                subject=code[0],
                task=task,
                name=name,
                repetition=int(code[1:]),
            )
        )
    return trials


def read_jigsaws(root: Path, columns: tuple[int, int, int] = JIGSAWS_DEFAULT_XYZ) -> list[Trial]:
    """All tasks under ``root``: a task folder itself or a folder of task folders."""
    root = Path(root)
    if not root.is_dir():
        raise DataError(f"{root}: not a folder")
    if list(root.glob("meta_file_*.txt")):
        return read_jigsaws_task(root, columns)
    tasks = sorted(p for p in root.iterdir() if p.is_dir() and list(p.glob("meta_file_*.txt")))
    if not tasks:
        raise DataError(f"{root}: no JIGSAWS task folder (with a meta_file_<Task>.txt) found")
    return [t for task in tasks for t in read_jigsaws_task(task, columns)]


def describe(trials: Sequence[Trial], window: int, stride: int = 30) -> dict:
    """Counts of a data set for a checkpoint's JSON: subjects per class, trials, windows, tasks."""
    labels = {t.subject: t.label for t in trials}
    return {
        "subjects": len(labels),
        "experts": sum(1 for v in labels.values() if v == EXPERT),
        "novices": sum(1 for v in labels.values() if v != EXPERT),
        "trials": len(trials),
        "windows": sum(max(0, (len(t.positions) - window) // stride + 1) for t in trials),
        "tasks": sorted({t.task for t in trials}),
    }


def folds(trials: Sequence[Trial], split: str) -> list[tuple[str, list[int], list[int]]]:
    """The ``split`` ("louo" or "loso") folds of a JIGSAWS data set, checked to be usable:
    both classes present, and enough users (2) or supertrials (3) to test, train and validate."""
    if len({t.label for t in trials}) < 2:
        raise DataError("the data needs both expert and novice trials")
    chosen = (louo_folds if split == "louo" else loso_folds)(trials)
    need, group = (2, "users") if split == "louo" else (3, "supertrials")
    if len(chosen) < need:
        raise DataError(
            f"{split.upper()} needs at least {need} {group} (one to test, the rest to train "
            f"and validate), found {len(chosen)}"
        )
    return chosen


def louo_folds(trials: Sequence[Trial]) -> list[tuple[str, list[int], list[int]]]:
    """Leave One User Out: one fold per user (8 in JIGSAWS); (name, train, test) indices."""
    return _folds(trials, lambda t: t.subject, "user")


def loso_folds(trials: Sequence[Trial]) -> list[tuple[str, list[int], list[int]]]:
    """Leave One SuperTrial Out: one fold per repetition index (5 in JIGSAWS)."""
    return _folds(trials, lambda t: str(t.repetition), "supertrial")


def _folds(trials, key, kind: str) -> list[tuple[str, list[int], list[int]]]:
    groups = sorted({key(t) for t in trials})
    return [
        (
            f"{kind} {g}",
            [i for i, t in enumerate(trials) if key(t) != g],
            [i for i, t in enumerate(trials) if key(t) == g],
        )
        for g in groups
    ]


def parse_columns(text: str) -> tuple[int, int, int]:
    """The one-based x, y, z kinematics columns ``"20,21,22"`` of a JIGSAWS file."""
    try:
        xyz = tuple(int(c) for c in text.split(","))
    except ValueError:
        xyz = ()
    if len(xyz) != 3 or not all(1 <= c <= JIGSAWS_COLUMNS for c in xyz):
        raise DataError(f"--columns {text!r}: expected three column numbers 1-{JIGSAWS_COLUMNS}")
    return xyz  # type: ignore[return-value]


def read_positions(path: Path, window: int) -> np.ndarray:
    """Positions (T, 3) m at 30 Hz from a ``.npy`` array or a ``.csv`` file (x, y, z columns,
    an optional header line); checked with :func:`check_positions`."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: file not found")
    suffix = path.suffix.lower()
    if suffix == ".npy":
        try:
            positions = np.load(path, allow_pickle=False)
        except (ValueError, OSError, EOFError):
            raise DataError(f"{path}: not a valid .npy array file") from None
        if not isinstance(positions, np.ndarray) or np.iscomplexobj(positions):
            raise DataError(f"{path}: expected a real-valued T x 3 array")
    elif suffix == ".csv":
        lines = [ln for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
        if lines and not _all_numbers(lines[0]):
            lines = lines[1:]  # a header line
        try:
            positions = np.array(
                [[float(v) for v in ln.split(",")] for ln in lines] or np.zeros((0, 3))
            )
        except ValueError as exc:
            raise DataError(f"{path}: cannot read numbers ({exc})") from None
        if len({len(ln.split(",")) for ln in lines}) > 1:
            raise DataError(f"{path}: rows have different numbers of columns")
    else:
        raise DataError(f"{path}: expected a .csv or .npy file")
    return check_positions(
        positions.reshape(len(positions), -1) if positions.size else positions, window, str(path)
    )


def _all_numbers(line: str) -> bool:
    try:
        [float(v) for v in line.split(",")]
    except ValueError:
        return False
    return True


def assess(model: SkillNet, positions: np.ndarray, stride: int) -> dict[str, Any]:
    """SkillNet's expert probability of the windows of ``positions`` (T, 3) m that start every
    ``stride`` samples, with its log-odds: ``windows``, one row each (``start_s``, ``end_s``,
    ``expert_prob``, ``expert_logit``), and ``expert_prob`` and ``expert_logit``, their
    means."""
    window, rate = model.config.window, model.config.rate_hz
    probs, logits = expert_scores(model, sliding_windows(positions, window, stride))
    rows = [
        {
            "start_s": k * stride / rate,
            "end_s": (k * stride + window) / rate,
            "expert_prob": float(p),
            "expert_logit": float(z),
        }
        for k, (p, z) in enumerate(zip(probs, logits, strict=True))
    ]
    return {
        "expert_prob": float(np.mean(probs)),
        "expert_logit": float(np.mean(logits)),
        "windows": rows,
    }
