"""Training and evaluation of SkillNet (torch and numpy only); checkpoints are
:mod:`skillsim.skillnet.checkpoint`'s.

Training: Adam with weight decay on windows of the training subjects, each batch augmented by
a random one of the 6 axis orders per window (optionally a random rotation); validation on
held-out subjects every epoch; early stopping on the validation loss, keeping the best
epoch's weights. Deterministic for a given seed and thread count.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch
from torch import nn

from skillsim.config import to_dict
from skillsim.progress import Tracker, untracked
from skillsim.skillnet import threads
from skillsim.skillnet.data import (
    AXIS_PERMUTATIONS,
    DataError,
    Trial,
    WindowSet,
    describe,
    folds,
    random_rotations,
    windows_of,
)
from skillsim.skillnet.model import EXPERT, SkillNet, SkillNetConfig, expert_probability
from skillsim.skillnet.reference import LogisticRegression, features


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """How SkillNet is trained."""

    epochs: int = 40
    batch_size: int = 256
    learning_rate: float = 5e-4
    weight_decay: float = 5e-2  # chosen on the validation loss among 4 settings
    patience: int = 6  # epochs without a better validation loss before stopping
    stride: int = 30  # samples between windows (1 s)
    rotations: bool = False  # also rotate each training window by a random rotation
    seed: int = 0
    threads: int = 2


@dataclasses.dataclass
class History:
    """Per-epoch training record."""

    train_loss: list[float] = dataclasses.field(default_factory=list)
    val_loss: list[float] = dataclasses.field(default_factory=list)
    val_window_accuracy: list[float] = dataclasses.field(default_factory=list)
    best_epoch: int = 0
    stopped_early: bool = False


def accuracies(prob_expert: np.ndarray, windows: WindowSet) -> dict[str, float]:
    """Window- and subject-level accuracy (majority vote of a subject's windows)."""
    predicted = np.where(prob_expert >= 0.5, EXPERT, 1 - EXPERT)
    window = float(np.mean(predicted == windows.y))
    correct = []
    for s in np.unique(windows.subject):
        mine = windows.subject == s
        votes = np.mean(predicted[mine] == EXPERT)
        truth = windows.y[mine][0]
        correct.append((votes > 0.5) == (truth == EXPERT) if votes != 0.5 else False)
    return {
        "window_accuracy": window,
        "subject_accuracy": float(np.mean(correct)),
        "windows": len(windows.y),
        "subjects": len(np.unique(windows.subject)),
    }


def evaluate(model: SkillNet, trials: Sequence[Trial], stride: int = 30) -> dict[str, float]:
    """Held-out accuracies of ``model`` on ``trials``."""
    windows = windows_of(trials, model.config.window, stride)
    return accuracies(expert_probability(model, windows.x), windows)


def reference_accuracy(
    train: Sequence[Trial], test: Sequence[Trial], window: int, stride: int = 30
) -> dict[str, float]:
    """The hand-made-feature reference classifier, trained on ``train``, tested on ``test``."""
    fit = windows_of(train, window, stride)
    held = windows_of(test, window, stride)
    classifier = LogisticRegression().fit(features(fit.x), (fit.y == EXPERT).astype(float))
    return accuracies(classifier.predict(features(held.x)), held)


def compare(
    model: SkillNet, fit: Sequence[Trial], test: Sequence[Trial], stride: int = 30
) -> dict[str, dict[str, float]]:
    """SkillNet and the reference classifier (fitted on ``fit``) on the same held-out trials."""
    return {
        "skillnet": evaluate(model, test, stride),
        "reference": reference_accuracy(fit, test, model.config.window, stride),
    }


def split_validation(trials: Sequence[Trial], split: str) -> tuple[list[Trial], list[Trial]]:
    """(fit, validation) parts of a JIGSAWS fold's training trials. JIGSAWS has two experts
    per task, too few to hold out whole users, so validation takes the last repetition of
    every training user (LOUO) or the last supertrial (LOSO): the fold's test users or
    supertrials stay unseen, and no trial is on both sides."""
    if split == "loso":
        last = max(t.repetition for t in trials)
        held = {t.name for t in trials if t.repetition == last}
    else:
        last_of: dict[str, int] = {}
        for t in trials:
            last_of[t.subject] = max(last_of.get(t.subject, 0), t.repetition)
        held = {
            t.name for t in trials if t.repetition == last_of[t.subject] and last_of[t.subject] > 1
        }
    return [t for t in trials if t.name not in held], [t for t in trials if t.name in held]


def cross_validate(
    trials: Sequence[Trial],
    split: str,
    fit: Callable[[list[Trial], list[Trial], str], tuple[SkillNet, History]],
    stride: int = 30,
) -> tuple[SkillNet, History, dict[str, Any]]:
    """Train and test on every ``split`` fold (``skillnet.data.folds``), training with
    ``fit(fit_trials, validation_trials, fold_name)``. Returns the last fold's model and
    history and the metrics: per fold, their mean, and which model is the returned one."""
    results, model, history = [], None, None
    chosen = folds(trials, split)
    for name, train_idx, test_idx in chosen:
        fit_part, val_part = split_validation([trials[i] for i in train_idx], split)
        if not val_part or not fit_part:
            missing = "validate" if not val_part else "train"
            raise DataError(
                f"fold {name} leaves no trial to {missing} on (LOUO validates on each training "
                "user's last repetition: users need at least two)"
            )
        model, history = fit(fit_part, val_part, name)
        results.append(
            {"fold": name, **compare(model, fit_part, [trials[i] for i in test_idx], stride)}
        )
    mean = {
        classifier: {
            k: float(np.mean([r[classifier][k] for r in results]))
            for k in ("window_accuracy", "subject_accuracy")
        }
        for classifier in ("skillnet", "reference")
    }
    assert model is not None and history is not None  # folds() returns at least two folds
    metrics = {"folds": results, "mean": mean, "saved_model": f"the last fold's ({chosen[-1][0]})"}
    return model, history, metrics


def _augment(x: np.ndarray, rng: np.random.Generator, rotations: bool) -> np.ndarray:
    """A random axis order (and optionally a random rotation) per window, (B, 3, N)."""
    orders = np.array(AXIS_PERMUTATIONS)[rng.integers(len(AXIS_PERMUTATIONS), size=len(x))]
    out = np.take_along_axis(x, orders[:, :, None], axis=1)
    if rotations:
        out = np.einsum("bij,bjn->bin", random_rotations(rng, len(x)), out)
    return out


def _train_epoch(
    model: SkillNet,
    optimiser: torch.optim.Optimizer,
    loss_fn: nn.Module,
    fit: WindowSet,
    rng: np.random.Generator,
    config: TrainConfig,
) -> float:
    """One pass over the training windows in a random order, each batch augmented; returns
    the mean training loss."""
    model.train()
    order = rng.permutation(len(fit.y))
    total = 0.0
    for start in range(0, len(order), config.batch_size):
        idx = order[start : start + config.batch_size]
        xb = torch.as_tensor(_augment(fit.x[idx], rng, config.rotations), dtype=torch.float32)
        yb = torch.as_tensor(fit.y[idx], dtype=torch.long)
        optimiser.zero_grad()
        loss = loss_fn(model(xb).logits, yb)
        loss.backward()
        optimiser.step()
        total += loss.item() * len(idx)
    return total / len(order)


def _validate(
    model: SkillNet, loss_fn: nn.Module, x: torch.Tensor, y: torch.Tensor
) -> tuple[float, float]:
    """Validation loss and window accuracy, in eval mode."""
    model.eval()
    with torch.no_grad():
        logits = torch.cat([model(x[i : i + 512]).logits for i in range(0, len(x), 512)])
        return float(loss_fn(logits, y)), float((logits.argmax(dim=1) == y).float().mean())


def train(
    train_trials: Sequence[Trial],
    val_trials: Sequence[Trial],
    model_config: SkillNetConfig | None = None,
    config: TrainConfig | None = None,
    progress: Callable[[int, int, dict[str, float]], None] | None = None,
    disjoint_by: str = "subject",
) -> tuple[SkillNet, History]:
    """Train SkillNet on ``train_trials``, validating on ``val_trials``.

    The two sets must not share a value of the trial attribute ``disjoint_by``: "subject"
    (the default; synthetic cohorts, LOUO) or "name" (LOSO, where the same users appear on both
    sides but never the same trial). ``progress(epoch, epochs, figures)`` is called after
    every epoch.
    """
    model_config = model_config or SkillNetConfig()
    config = config or TrainConfig()
    overlap = {getattr(t, disjoint_by) for t in train_trials} & {
        getattr(t, disjoint_by) for t in val_trials
    }
    if overlap:
        raise DataError(f"{disjoint_by}s on both sides of the split: {sorted(overlap)[:3]}")
    with threads.using(config.threads):
        return _train(train_trials, val_trials, model_config, config, progress)


def _train(
    train_trials: Sequence[Trial],
    val_trials: Sequence[Trial],
    model_config: SkillNetConfig,
    config: TrainConfig,
    progress: Callable[[int, int, dict[str, float]], None] | None,
) -> tuple[SkillNet, History]:
    """:func:`train` on checked sets, on torch's current threads."""
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    fit = windows_of(train_trials, model_config.window, config.stride)
    val = windows_of(val_trials, model_config.window, config.stride)
    model = SkillNet(model_config)
    optimiser = torch.optim.AdamW(
        model.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay
    )
    loss_fn = nn.CrossEntropyLoss()
    history, stopping = History(), EarlyStopping(config.patience)
    val_x = torch.as_tensor(val.x)
    val_y = torch.as_tensor(val.y, dtype=torch.long)
    for epoch in range(1, config.epochs + 1):
        train_loss = _train_epoch(model, optimiser, loss_fn, fit, rng, config)
        val_loss, val_acc = _validate(model, loss_fn, val_x, val_y)
        history.train_loss.append(train_loss)
        history.val_loss.append(val_loss)
        history.val_window_accuracy.append(val_acc)
        stop = stopping.update(model, epoch, val_loss)
        if progress is not None:
            progress(
                epoch,
                config.epochs,
                {"train_loss": train_loss, "val_loss": val_loss, "val_accuracy": val_acc},
            )
        if stop:
            history.stopped_early = True
            break
    history.best_epoch = stopping.restore(model)
    return model, history


@dataclasses.dataclass
class EarlyStopping:
    """Early stopping on a validation loss: keeps the weights of the epoch with the lowest
    loss (better by more than 1e-6) and says when ``patience`` epochs passed without one."""

    patience: int
    best_loss: float = np.inf
    best_epoch: int = 0
    waited: int = 0
    state: dict[str, torch.Tensor] | None = None

    def update(self, model: nn.Module, epoch: int, val_loss: float) -> bool:
        """Record ``epoch``'s ``val_loss`` (keeping ``model``'s weights if it is the best);
        True when training should stop."""
        if val_loss < self.best_loss - 1e-6:
            self.best_loss, self.waited, self.best_epoch = val_loss, 0, epoch
            self.state = {k: v.detach().clone() for k, v in model.state_dict().items()}
        else:
            self.waited += 1
        return self.waited >= self.patience

    def restore(self, model: nn.Module) -> int:
        """Load the best epoch's weights into ``model`` (eval mode); returns that epoch."""
        if self.state is None:
            raise DataError("the validation loss was never finite: check the data for bad values")
        model.load_state_dict(self.state)
        model.eval()
        return self.best_epoch


#: how a run trains one model: ``fit(fit_trials, validation_trials, label, disjoint_by)``
Fit = Callable[[list[Trial], list[Trial], str, str], tuple[SkillNet, History]]


@dataclasses.dataclass
class TrainingRun:
    """A trained model with what a checkpoint records of its training: the data's
    ``description``, the held-out ``metrics`` and the ``rows`` of the accuracy table
    (evaluation name, {"skillnet": ..., "reference": ...})."""

    model: SkillNet
    history: History
    description: dict[str, Any]
    metrics: dict[str, Any]
    rows: list[tuple[str, dict[str, Any]]]

    def meta(self, config: TrainConfig, command: str) -> dict[str, Any]:
        """The checkpoint's metadata (its JSON beside the weights, less the model config)."""
        return {
            "train": to_dict(config),
            "data": self.description,
            "metrics": self.metrics,
            "history": dataclasses.asdict(self.history),
            "command": command,
        }


def fitter(config: TrainConfig, tracker: Tracker = untracked) -> Fit:
    """The :data:`Fit` that trains with ``config``; ``tracker(label, "epochs", epochs)``
    gives the ``update(epoch, status)`` that each model's epochs report to."""

    def fit(fit_trials: list[Trial], val_trials: list[Trial], label: str, disjoint_by: str):
        with tracker(f"training {label}", "epochs", config.epochs) as update:
            return train(
                fit_trials,
                val_trials,
                config=config,
                progress=lambda epoch, _, f: update(
                    epoch, f"val loss {f['val_loss']:.3f} acc {f['val_accuracy']:.3f}"
                ),
                disjoint_by=disjoint_by,
            )

    return fit


def train_held_out(
    sets: dict[str, tuple[dict[str, Any], list[Trial]]], config: TrainConfig, fit: Fit
) -> TrainingRun:
    """Train on ``sets["train"]``, validate on ``sets["val"]`` and test on ``sets["test"]``
    (held-out subjects); ``sets`` maps split -> (its cohort's config, its trials)."""
    window = SkillNetConfig().window
    description = {
        "source": "synthetic",
        **{
            {"val": "validation"}.get(split, split): {
                **describe(trials, window, config.stride),
                "cohort": cohort_config,
            }
            for split, (cohort_config, trials) in sets.items()
        },
    }
    train_set, val_set, test_set = (sets[k][1] for k in ("train", "val", "test"))
    model, history = fit(train_set, val_set, "SkillNet", "subject")
    metrics = compare(model, train_set, test_set, config.stride)
    return TrainingRun(model, history, description, metrics, [("held-out subjects", metrics)])


def train_folds(
    trials: Sequence[Trial], split: str, source: str, config: TrainConfig, fit: Fit
) -> TrainingRun:
    """Cross-validate on the ``split`` folds of a JIGSAWS data set (``source`` names it)."""
    description = {
        "source": source,
        "split": split,
        "all": describe(trials, SkillNetConfig().window, config.stride),
    }
    try:
        model, history, metrics = cross_validate(
            trials,
            split,
            lambda fit_part, val_part, name: fit(fit_part, val_part, name, "name"),
            config.stride,
        )
    except DataError as exc:
        raise DataError(f"--data {source}: {exc}") from None
    rows = [(r["fold"], r) for r in metrics["folds"]] + [("mean over folds", metrics["mean"])]
    return TrainingRun(model, history, description, metrics, rows)
