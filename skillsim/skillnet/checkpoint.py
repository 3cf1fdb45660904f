"""Checkpoints of SkillNet and of the graded skill score: ``NAME.safetensors`` (weights, no
pickle) with ``NAME.json`` beside it (the model config, the training config, the data
description, held-out metrics and library versions). Loading needs no trainer."""

from __future__ import annotations

import dataclasses
import json
import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from skillsim.config import ConfigError, build
from skillsim.outputs import atomic, to_json
from skillsim.skillnet.data import DataError
from skillsim.skillnet.model import SkillNet, SkillNetConfig
from skillsim.skillnet.score import ScoreConfig, ScoreNet
from skillsim.skillnet.threads import limited

CHECKPOINT_FORMAT = "skillsim-skillnet/1"
SCORE_FORMAT = "skillsim-skill-score/1"

WEIGHTS_DIR = Path(__file__).resolve().parent.parent / "weights"
#: the checkpoint every command loads unless told otherwise (``skillsim/weights/``)
DEFAULT_WEIGHTS = WEIGHTS_DIR / "skillnet.safetensors"
#: the graded skill score's shipped checkpoint
DEFAULT_SCORE_WEIGHTS = WEIGHTS_DIR / "skill_score.safetensors"

#: model class -> (its config class, checkpoint format, file stem in a folder)
_KINDS: dict[type, tuple[type, str, str]] = {
    SkillNet: (SkillNetConfig, CHECKPOINT_FORMAT, "skillnet"),
    ScoreNet: (ScoreConfig, SCORE_FORMAT, "skill_score"),
}


class CheckpointError(DataError):
    """A missing, corrupt or mismatched checkpoint."""


def library_versions() -> dict[str, str]:
    """Versions of the libraries a checkpoint depends on."""
    out = {"python": platform.python_version()}
    for name in ("skillsim", "torch", "numpy", "safetensors", "mujoco"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def save_checkpoint(
    model: SkillNet | ScoreNet, path: Path, meta: dict[str, Any]
) -> tuple[Path, Path]:
    """Write ``path`` (.safetensors) and the JSON beside it; returns both paths."""
    path = Path(path).with_suffix(".safetensors")
    info = path.with_suffix(".json")
    tensors = {k: v.detach().contiguous() for k, v in model.state_dict().items()}
    fmt = _KINDS[type(model)][1]
    document = {
        "format": fmt,
        "model": dataclasses.asdict(model.config),
        **meta,
        "versions": library_versions(),
    }
    with atomic(path) as tmp_weights, atomic(info) as tmp_info:
        save_file(tensors, str(tmp_weights), metadata={"format": fmt})
        tmp_info.write_text(to_json(document))
    return path, info


def load_checkpoint(path: str | Path | None = None) -> tuple[SkillNet, dict[str, Any]]:
    """Load a SkillNet checkpoint (``X.safetensors`` with ``X.json`` beside it, or a folder
    holding ``skillnet.*``; None: the shipped weights) in eval mode.

    Raises :class:`CheckpointError` for a missing or corrupt file or a mismatch between the
    JSON's model config and the stored tensors.
    """
    model, meta = _load(SkillNet, DEFAULT_WEIGHTS if path is None else Path(path))
    assert isinstance(model, SkillNet)
    return model, meta


def load_score(path: str | Path | None = None) -> tuple[ScoreNet, dict[str, Any]]:
    """Load a graded skill score checkpoint (a file or a folder holding ``skill_score.*``;
    None: the shipped weights), as :func:`load_checkpoint` does."""
    model, meta = _load(ScoreNet, DEFAULT_SCORE_WEIGHTS if path is None else Path(path))
    assert isinstance(model, ScoreNet)
    return model, meta


@limited()
def _load(kind: type, path: Path) -> tuple[SkillNet | ScoreNet, dict[str, Any]]:
    """Load a checkpoint of the model class ``kind`` from ``path`` (a file or a folder)."""
    config_class, fmt, stem = _KINDS[kind]
    if path.is_dir():  # a `skillsim train --out` folder
        path = path / f"{stem}.safetensors"
    weights, info = path.with_suffix(".safetensors"), path.with_suffix(".json")
    for needed in (weights, info):
        if not needed.is_file():
            raise CheckpointError(f"{needed}: checkpoint file not found")
    try:
        meta = json.loads(info.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise CheckpointError(f"{info}: not valid JSON ({exc})") from None
    if not isinstance(meta, dict) or not isinstance(meta.get("model"), dict):
        raise CheckpointError(f"{info}: no 'model' table")
    try:
        config = build(config_class, meta["model"], f"{info}: model")
    except ConfigError as exc:
        raise CheckpointError(str(exc)) from None
    if meta.get("format") != fmt:
        raise CheckpointError(f"{info}: format {meta.get('format')!r}, expected {fmt!r}")
    try:
        tensors = load_file(str(weights))
    except (SafetensorError, OSError, ValueError) as exc:
        raise CheckpointError(f"{weights}: corrupt weights file ({exc})") from None
    model = kind(config)
    expected = model.state_dict()
    missing = sorted(set(expected) - set(tensors))
    extra = sorted(set(tensors) - set(expected))
    if missing or extra:
        raise CheckpointError(
            f"{weights}: tensors do not match the config in {info.name} "
            f"(missing {missing[:3]}, unexpected {extra[:3]})"
        )
    for key, tensor in tensors.items():
        if tensor.dtype != expected[key].dtype:
            raise CheckpointError(
                f"{weights}: tensor {key!r} is {tensor.dtype}, expected {expected[key].dtype}"
            )
        if tensor.is_floating_point() and not torch.isfinite(tensor).all():
            raise CheckpointError(f"{weights}: tensor {key!r} has non-finite values")
        if tensor.shape != expected[key].shape:
            raise CheckpointError(
                f"{weights}: tensor {key!r} has shape {tuple(tensor.shape)}, the config in "
                f"{info.name} needs {tuple(expected[key].shape)}"
            )
    model.load_state_dict(tensors)
    model.eval()
    return model, meta
