"""The graded skill score: 0 (novice) to 1 (expert), from a network trained for it.

The paper's SkillNet is a classifier of who a hand is: tremor and jitter, which do not learn,
carry its classes, it never sees the target, and its posterior is flat where novices sit. So
it cannot draw a learning curve. This model is the paper's network (the FFT block, the three
convolution blocks, the dense latent layer) with a one-output head, trained by regression on
the ``graded`` cohort (``skillsim.cohort``: subjects anywhere between expert and novice, on
every task including the practice tasks), with a choice of

* **input** (``ScoreConfig.input``): ``hand``, the paper's window of tip positions; ``error``,
  the tip minus the target it tracks (lag and slow wander show there; the path itself does
  not); ``both``, the two stacked (6 channels);
* **target** (``ScoreConfig.target``): ``learnable``, 1 minus the subject's novice weight of
  the traits practice changes (submovements, wander, internal model); ``all``, 1 minus the
  mean of that weight and the fixed traits' (tremor, jitter, delay).

``benchmarks/score_alternatives.py`` trains all six and measures each; the shipped weights
(``skillsim/weights/skill_score.*``) are the choice its table supports, made from one command
(``skillsim train --model score``). Training: soft-label binary cross-entropy on the score's
logit, the paper's augmentation (a random axis order per window, the same for both stacked
signals), early stopping on the validation loss.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any, Literal

import numpy as np
import torch
from torch import nn

from skillsim.config import bounded, check_bounds, require
from skillsim.progress import Tracker, untracked
from skillsim.skillnet import threads
from skillsim.skillnet.data import AXIS_PERMUTATIONS, DataError, Trial, sliding_windows
from skillsim.skillnet.model import EXPERT, _block, fft_block
from skillsim.skillnet.threads import limited
from skillsim.skillnet.train import EarlyStopping, TrainConfig

INPUTS = ("hand", "error", "both")
TARGETS = ("learnable", "all")


@dataclasses.dataclass(frozen=True)
class ScoreConfig:
    """Architecture and definition of the graded score; saved with every checkpoint."""

    #: what the network sees: "hand" (tip positions), "error" (tip - target) or "both"
    input: Literal["hand", "error", "both"] = "both"
    #: what it is trained to give: "learnable" traits' skill, or "all" traits'
    target: Literal["learnable", "all"] = "learnable"
    #: samples per window (N)
    window: int = bounded(600, 8, 20000, "samples")
    #: sampling rate of the windows
    rate_hz: float = 30.0
    #: size of the latent feature vector
    latent_dim: int = bounded(32, 1, 4096)
    #: added to |X| / N before the log
    log_floor_m: float = bounded(1e-9, 0.0, 1e-3, "m", above=True, below=True)

    def __post_init__(self) -> None:
        check_bounds(self)
        require(self.input in INPUTS, "input", f"one of {', '.join(INPUTS)}", self.input)
        require(self.target in TARGETS, "target", f"one of {', '.join(TARGETS)}", self.target)
        require(self.rate_hz == 30.0, "rate_hz", "30 Hz", self.rate_hz)

    @property
    def channels(self) -> int:
        """Input channels: 3, or 6 for ``both``."""
        return 6 if self.input == "both" else 3


def model_input(positions: np.ndarray, target: np.ndarray, kind: str) -> np.ndarray:
    """The signal the score sees, (T, C) m, from tip ``positions`` and ``target`` (T, 3) m."""
    positions = np.asarray(positions, dtype=float)
    if kind == "hand":
        return positions
    error = positions - np.asarray(target, dtype=float)
    return error if kind == "error" else np.concatenate([positions, error], axis=1)


def true_score(weights: tuple[float, float], target: str) -> float:
    """The skill a graded subject's novice ``weights`` (learnable, fixed) define, in [0, 1]."""
    learnable, fixed = weights
    return 1.0 - (learnable if target == "learnable" else (learnable + fixed) / 2)


class ScoreNet(nn.Module):
    """The paper's network with a one-output head: windows (B, C, N) m -> score logits (B,)."""

    def __init__(self, config: ScoreConfig | None = None) -> None:
        super().__init__()
        self.config = config or ScoreConfig()
        c = self.config
        self.block1 = _block(c.channels, 4)
        self.block2 = _block(4, 4)
        self.block3 = _block(4, 8, stride=2)
        self.dense = nn.Linear(8 * ((c.window + 1) // 2), c.latent_dim)
        self.head = nn.Linear(c.latent_dim, 1)

    @limited()
    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """The score's logit (B,) of windows ``x`` (B, C, N) in m."""
        c = self.config
        if x.dim() != 3 or x.shape[1] != c.channels or x.shape[2] != c.window:
            raise ValueError(
                f"the skill score expects windows of shape (B, {c.channels}, {c.window}), "
                f"got {tuple(x.shape)}"
            )
        f1 = self.block1(fft_block(x, c.log_floor_m))
        f3 = self.block3(self.block2(f1) + f1)
        return self.head(torch.relu(self.dense(f3.flatten(1))))[:, 0]


def window_scores(model: ScoreNet, windows: np.ndarray, batch: int = 512) -> np.ndarray:
    """Scores in [0, 1] (W,) of windows (W, C, N) m, in eval mode."""
    model.eval()
    out = []
    with torch.no_grad():
        for start in range(0, len(windows), batch):
            chunk = torch.as_tensor(np.ascontiguousarray(windows[start : start + batch]))
            out.append(torch.sigmoid(model(chunk.float())).numpy())
    return np.concatenate(out) if out else np.zeros(0)


def trial_score(
    model: ScoreNet, positions: np.ndarray, target: np.ndarray, stride: int | None = None
) -> float | None:
    """The mean score of a trial's back-to-back windows (``stride``: samples between window
    starts, default the window), from tip ``positions`` and ``target`` (T, 3) m at 30 Hz;
    None if shorter than one window."""
    window = model.config.window
    if len(positions) < window:
        return None
    signal = model_input(positions, target, model.config.input)
    windows = sliding_windows(signal, window, stride or window)
    return float(window_scores(model, windows).mean())


@dataclasses.dataclass
class ScoreWindows:
    """Windows of graded trials: ``x`` (W, C, N) float32 m, ``y`` (W,) true scores, and each
    window's subject index (into ``subjects``)."""

    x: np.ndarray
    y: np.ndarray
    subject: np.ndarray
    subjects: list[str]


def score_windows(
    trials: Sequence[Trial],
    targets: Callable[[Trial], np.ndarray],
    config: ScoreConfig,
    stride: int = 30,
) -> ScoreWindows:
    """Cut graded ``trials`` into windows of ``config.input``; ``targets(trial)`` gives the
    target (T, 3) m each trial tracked. Every trial must carry its subject's weights."""
    subjects = sorted({t.subject for t in trials})
    index = {s: i for i, s in enumerate(subjects)}
    parts, scores, owners = [], [], []
    for trial in trials:
        if trial.weights is None:
            raise DataError(f"trial {trial.name}: no skill weights (not a graded cohort)")
        signal = model_input(trial.positions, targets(trial), config.input)
        windows = sliding_windows(signal, config.window, stride).astype(np.float32)
        parts.append(windows)
        scores.append(np.full(len(windows), true_score(trial.weights, config.target)))
        owners.append(np.full(len(windows), index[trial.subject]))
    if not parts:
        raise DataError("no graded trial to cut into windows")
    return ScoreWindows(
        np.concatenate(parts),
        np.concatenate(scores).astype(np.float32),
        np.concatenate(owners),
        subjects,
    )


def _augment(x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A random axis order per window, the same for each stacked 3-axis signal, (B, C, N)."""
    orders = np.array(AXIS_PERMUTATIONS)[rng.integers(len(AXIS_PERMUTATIONS), size=len(x))]
    groups = [
        np.take_along_axis(x[:, k : k + 3], orders[:, :, None], axis=1)
        for k in range(0, x.shape[1], 3)
    ]
    return np.concatenate(groups, axis=1)


@dataclasses.dataclass
class ScoreHistory:
    """Per-epoch training record."""

    train_loss: list[float] = dataclasses.field(default_factory=list)
    val_loss: list[float] = dataclasses.field(default_factory=list)
    best_epoch: int = 0
    stopped_early: bool = False


def _loss(model: ScoreNet, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    return nn.functional.binary_cross_entropy_with_logits(model(x), y)


def train(
    fit: ScoreWindows,
    val: ScoreWindows,
    config: ScoreConfig,
    train_config: TrainConfig,
    tracker: Tracker = untracked,
) -> tuple[ScoreNet, ScoreHistory]:
    """Train a :class:`ScoreNet` on ``fit``, early-stopped on ``val`` (disjoint subjects),
    with ``train_config`` (SkillNet's: epochs, batch, learning rate, weight decay, patience,
    seed, threads; its ``stride`` and ``rotations`` do not apply)."""
    if set(fit.subjects) & set(val.subjects):
        raise DataError("subjects on both sides of the split")
    tc = train_config
    with threads.using(tc.threads), tracker("training the skill score", "epochs", tc.epochs) as up:
        torch.manual_seed(tc.seed)
        rng = np.random.default_rng(tc.seed)
        model = ScoreNet(config)
        optimiser = torch.optim.AdamW(
            model.parameters(), lr=tc.learning_rate, weight_decay=tc.weight_decay
        )
        history, stopping = ScoreHistory(), EarlyStopping(tc.patience)
        val_x, val_y = torch.as_tensor(val.x), torch.as_tensor(val.y)
        for epoch in range(1, tc.epochs + 1):
            history.train_loss.append(_epoch(model, optimiser, fit, rng, tc.batch_size))
            model.eval()
            with torch.no_grad():
                logits = torch.cat([model(val_x[k : k + 512]) for k in range(0, len(val_x), 512)])
                val_loss = float(nn.functional.binary_cross_entropy_with_logits(logits, val_y))
            history.val_loss.append(val_loss)
            stop = stopping.update(model, epoch, val_loss)
            up(epoch, f"val loss {val_loss:.4f}")
            if stop:
                history.stopped_early = True
                break
    history.best_epoch = stopping.restore(model)
    return model, history


def _epoch(
    model: ScoreNet,
    optimiser: torch.optim.Optimizer,
    fit: ScoreWindows,
    rng: np.random.Generator,
    batch_size: int,
) -> float:
    """One pass over ``fit`` in a random order, each batch augmented; the mean loss."""
    model.train()
    order = rng.permutation(len(fit.y))
    total = 0.0
    for start in range(0, len(order), batch_size):
        idx = order[start : start + batch_size]
        xb = torch.as_tensor(_augment(fit.x[idx], rng), dtype=torch.float32)
        optimiser.zero_grad()
        loss = _loss(model, xb, torch.as_tensor(fit.y[idx]))
        loss.backward()
        optimiser.step()
        total += loss.item() * len(idx)
    return total / len(order)


def evaluate(model: ScoreNet, windows: ScoreWindows) -> dict[str, float]:
    """How the score matches the truth on held-out ``windows``: Pearson r and RMSE per
    window and per subject (the mean of its windows), and the subjects' count."""
    predicted = window_scores(model, windows.x)
    per_subject = [
        (predicted[windows.subject == s].mean(), windows.y[windows.subject == s][0])
        for s in np.unique(windows.subject)
    ]
    guess, truth = np.array(per_subject).T
    return {
        "window_r": float(np.corrcoef(predicted, windows.y)[0, 1]),
        "window_rmse": float(np.sqrt(np.mean((predicted - windows.y) ** 2))),
        "subject_r": float(np.corrcoef(guess, truth)[0, 1]),
        "subject_rmse": float(np.sqrt(np.mean((guess - truth) ** 2))),
        "subjects": len(per_subject),
    }


def class_accuracy(
    model: ScoreNet, trials: Sequence[Trial], targets: Callable[[Trial], np.ndarray]
) -> dict[str, float]:
    """Expert-vs-novice accuracy of ``score >= 0.5`` as expert on labelled (not graded)
    ``trials``: per window and per subject (the majority of its windows), as SkillNet's
    :func:`skillsim.skillnet.train.accuracies`."""
    marked = [
        dataclasses.replace(t, weights=(0.0, 0.0) if t.label == EXPERT else (1.0, 1.0))
        for t in trials
    ]
    windows = score_windows(marked, targets, dataclasses.replace(model.config, target="all"))
    truth = windows.y >= 0.5
    said = window_scores(model, windows.x) >= 0.5
    votes = [
        np.mean(said[windows.subject == s] == truth[windows.subject == s]) > 0.5
        for s in np.unique(windows.subject)
    ]
    return {
        "window_accuracy": float(np.mean(said == truth)),
        "subject_accuracy": float(np.mean(votes)),
        "windows": len(truth),
        "subjects": len(votes),
    }


@dataclasses.dataclass
class ScoreRun:
    """A trained score with what its checkpoint records: ``meta`` (training config, data,
    held-out metrics, history) and the ``rows`` of the terminal's table."""

    model: ScoreNet
    meta: dict[str, Any]
    rows: list[tuple[str, str]]


def train_held_out(
    sets: dict[str, tuple[dict[str, Any], list[Trial]]],
    labelled_test: Sequence[Trial],
    targets: Callable[[Trial], np.ndarray],
    config: ScoreConfig,
    train_config: TrainConfig,
    tracker: Tracker = untracked,
    skillnet_accuracy: dict[str, float] | None = None,
) -> ScoreRun:
    """Train on ``sets["train"]``, stop early on ``sets["val"]``, measure on ``sets["test"]``
    (held-out graded subjects) and on ``labelled_test`` (held-out experts and novices,
    beside ``skillnet_accuracy``, the paper SkillNet's on them); ``sets`` maps split ->
    (its cohort's config, its trials)."""
    fit, val, test = (
        score_windows(sets[split][1], targets, config) for split in ("train", "val", "test")
    )
    model, history = train(fit, val, config, train_config, tracker)
    held_out = evaluate(model, test)
    accuracy = class_accuracy(model, labelled_test, targets)
    metrics = {"held_out_graded": held_out, "expert_vs_novice": accuracy}
    rows = [
        ("held-out graded subjects: r (subject mean)", f"{held_out['subject_r']:.3f}"),
        ("held-out graded subjects: RMSE", f"{held_out['subject_rmse']:.3f}"),
        ("experts vs novices: window accuracy", f"{accuracy['window_accuracy']:.3f}"),
        ("experts vs novices: subject accuracy", f"{accuracy['subject_accuracy']:.3f}"),
    ]
    if skillnet_accuracy is not None:
        metrics["skillnet_expert_vs_novice"] = skillnet_accuracy
        rows += [
            ("SkillNet: window accuracy", f"{skillnet_accuracy['window_accuracy']:.3f}"),
            ("SkillNet: subject accuracy", f"{skillnet_accuracy['subject_accuracy']:.3f}"),
        ]
    data = {
        {"val": "validation"}.get(split, split): {
            "subjects": len({t.subject for t in trials}),
            "trials": len(trials),
            "tasks": sorted({t.task for t in trials}),
            "cohort": cohort_config,
        }
        for split, (cohort_config, trials) in sets.items()
    }
    meta = {
        "train": dataclasses.asdict(train_config),
        "data": data,
        "metrics": metrics,
        "history": dataclasses.asdict(history),
    }
    return ScoreRun(model, meta, rows)
