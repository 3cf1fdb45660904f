"""Skill transfer: turn the trainee's window N into an enhanced window C using a mentor's E.

Two methods, kept apart:

``paper`` (Sec. II-B, Eq. 1-5, exact). C starts at N and takes ``iterations`` plain gradient
steps C <- C - lambda dL/dC on L = alpha L_intention + beta L_skill, C in metres.

* L_skill = sum over SkillNet's three feature maps (block 1, block 2 after the residual,
  block 3) of the Frobenius distance ||G(F_E) - G(F_C)||, with the Gram matrix
  G(F) = F F^T / L of a (channels, L) map, i.e. normalised by the map's length L (so each
  entry is the mean product of two channels, as in Gatys et al. up to a constant).
* L_intention = ||C - N|| (Frobenius, m; "trajectory") or ||f_C - f_N|| (latent vectors).
  The trajectory form's gradient is zero at C = N, so alpha does nothing on the first step.
* The step acts on metres, and the change per step scales with 1/unit²: an estimate
  before the implementation expected millimetres, but with this SkillNet (log-spectrum input) one
  step of lambda = 0.1 moves C by tenths of a metre (``docs/reproduce``). Nothing bounds the
  deviation; it is reported.

``skill`` (the product's). What our measurements showed: SkillNet's Gram
and classifier gradients raise the expert probability by adding high-frequency content, not
by removing tremor. The product therefore looks for the smallest deviation that reaches the
mentor's level: C minimises a unit-free smoothness prior, the minimum-jerk energy
J(C) = ||D3 C||^2 / ||D3 N||^2 (D3 = third difference along time; Flash & Hogan), plus
``skill_weight`` times the Gram loss above normalised by its value at N, subject to
|C[t] - N[t]| <= b at every sample (the intention constraint, hard). Projected gradient
descent in mm with the exact step 1 / Lipschitz(J) (independent of the units of C) runs
``steps_per_bound`` steps at each bound b of a geometric schedule from
``start_deviation_m`` to ``max_deviation_m`` (warm-started: a larger ball contains the last
solution). After each bound SkillNet judges C; the descent stops when the expert probability
has gained ``target_gain_pct`` points and C's tremor and noise energy are at or below both
N's and the mentor's ("target"), when the largest bound is done without that ("deviation
bound"), or at ``max_iterations`` steps ("iteration cap"). Because the bound is tight and
enforced per sample, C spends its deviation where the tremor is: at the same max deviation it
removes far more tremor than a zero-phase low-pass of N (``skillsim reproduce``).

Windows are (T, 3) positions in metres at 30 Hz, T = SkillNet's window (600).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import typing

import numpy as np
import torch

from skillsim import kernels, metrics
from skillsim.config import SkillsimError, bounded, check_bounds
from skillsim.skillnet.data import DataError, check_positions
from skillsim.skillnet.model import EXPERT, SkillNet, SkillNetOutput, eval_forward, judge
from skillsim.skillnet.threads import limited


@dataclasses.dataclass(frozen=True)
class PaperTransferConfig:
    """The paper's skill transfer (Sec. II-B, Eq. 1-5), implemented literally.

    C starts at N; ``iterations`` gradient steps C <- C - ``step`` dL/dC on
    L = ``alpha`` L_intention + ``beta`` L_skill. The step acts on C in metres: the change per
    step scales with 1/unit^2, so the paper's lambda = 0.1 is only meaningful with its units
    (unknown). ``intention``: "trajectory" = ||C - N||, "latent" = ||f_C - f_N||.
    """

    alpha: float = bounded(1e-3, 0.0, 1e6)
    beta: float = bounded(1e-3, 0.0, 1e6)
    step: float = bounded(0.1, 0.0, 1e6)
    iterations: int = bounded(1, 1, 1000)
    intention: typing.Literal["trajectory", "latent"] = "trajectory"

    def __post_init__(self) -> None:
        check_bounds(self)


@dataclasses.dataclass(frozen=True)
class SkillTransferConfig:
    """The product's skill transfer (``skillsim.transfer``): the minimum-jerk window within a
    growing per-sample deviation bound, judged by SkillNet, toward the mentor's level.

    ``max_deviation_m``: hard bound on |C[t] - N[t]| at every sample, never exceeded.
    ``start_deviation_m``, ``bound_growth``: the first bound tried and the factor between two.
    ``steps_per_bound``: projected gradient steps at each bound before SkillNet judges C.
    ``target_gain_pct``: the expert-probability gain (percentage points) that, with tremor and
    noise energy at or below both N's and the mentor's, stops the descent.
    ``skill_weight``: weight of the Gram skill loss relative to the smoothness prior.
    ``max_iterations``: cap on the gradient steps.
    """

    max_deviation_m: float = bounded(1e-3, 0.0, 0.01, "m", above=True)
    start_deviation_m: float = bounded(5e-5, 0.0, 0.01, "m", above=True)
    bound_growth: float = bounded(1.25, 1.01, 10.0)
    steps_per_bound: int = bounded(10, 1, 1000)
    target_gain_pct: float = bounded(20.0, 0.0, 100.0, "percentage points")
    skill_weight: float = bounded(0.0, 0.0, 1e3)
    max_iterations: int = bounded(300, 1, 10000)

    def __post_init__(self) -> None:
        check_bounds(self)


TransferConfig = PaperTransferConfig | SkillTransferConfig

STOP_TARGET = "target"
STOP_BOUND = "deviation bound"
STOP_CAP = "iteration cap"
STOP_ITERATIONS = "iterations done"  # the paper's fixed iteration count


class TransferError(SkillsimError, FloatingPointError):
    """The transfer produced a non-finite window; a guided session stops as diverged."""


#: 3rd-difference operator's largest squared singular value (|1 - 3 + 3 - 1| pattern: 2^6)
_JERK_LIPSCHITZ = 64.0


@dataclasses.dataclass(frozen=True)
class TransferResult:
    """One transfer. ``enhanced``: C (T, 3) m. ``expert_before`` / ``expert_after``: SkillNet's
    P(expert) of N and C. ``iterations``: gradient steps taken. ``stop_reason``: which stop
    fired (``STOP_*``). ``bound_m``: the deviation bound C was found under (``skill``)."""

    enhanced: np.ndarray
    expert_before: float
    expert_after: float
    iterations: int
    stop_reason: str
    bound_m: float | None = None

    @property
    def skill_enhancement_pct(self) -> float:
        """Gain of P(expert), percentage points."""
        return metrics.skill_enhancement(self.expert_before, self.expert_after)


def check_window(window: np.ndarray, length: int, source: str) -> np.ndarray:
    """A (``length``, 3) finite window in m as float64, or :class:`DataError` naming ``source``."""
    window = check_positions(window, length, source)
    if window.shape[0] != length:
        raise DataError(
            f"{source}: {window.shape[0]} samples; a window is exactly {length} "
            f"({length / 30:.0f} s at 30 Hz)"
        )
    return window


def gram(feature: torch.Tensor) -> torch.Tensor:
    """Gram matrices (B, c, c) of feature maps (B, c, L), normalised by L."""
    return feature @ feature.transpose(1, 2) / feature.shape[-1]


def _as_batch(window: np.ndarray | torch.Tensor) -> torch.Tensor:
    """(T, 3) m -> (1, 3, T) float32."""
    return torch.as_tensor(np.asarray(window).T[None], dtype=torch.float32)


def _fingerprint(model: SkillNet) -> str:
    """A digest of ``model``'s architecture and weights."""
    digest = hashlib.sha256(repr(model.config).encode())
    for name, tensor in model.state_dict().items():
        digest.update(name.encode())
        digest.update(tensor.detach().cpu().numpy().tobytes())
    return digest.hexdigest()


@limited()
def _gradient(loss: torch.Tensor, wrt: torch.Tensor) -> torch.Tensor:
    """d ``loss`` / d ``wrt`` (SkillNet's backward pass, on skillsim's threads)."""
    (gradient,) = torch.autograd.grad(loss, wrt)
    return gradient


def _frobenius(x: torch.Tensor) -> torch.Tensor:
    """||x||, with the subgradient 0 at x = 0."""
    return torch.linalg.vector_norm(x.flatten())


class Transfer:
    """A transfer method with a fixed SkillNet ``model`` and mentor window ``mentor`` (T, 3) m;
    :class:`PaperTransfer` and :class:`SkillTransfer` are the two (:func:`make_transfer`
    picks one by its config).

    The mentor's Gram matrices and band energies are computed once; :meth:`__call__` enhances
    one trainee window. ``model`` is put in eval mode with its parameters frozen
    (``requires_grad=False``): gradients are only ever taken with respect to C.
    """

    def __init__(self, model: SkillNet, mentor: np.ndarray, config: TransferConfig) -> None:
        self.model = model.eval()
        for parameter in self.model.parameters():
            parameter.requires_grad_(False)
        self.window = model.config.window
        self.rate_hz = model.config.rate_hz
        self.config = config
        self.mentor = check_window(mentor, self.window, "mentor")
        with torch.no_grad():
            out = self.model(_as_batch(self.mentor))
        self.mentor_grams = [gram(f) for f in out.features]
        self.mentor_expert = float(out.expert_prob[0])
        self.mentor_tremor, self.mentor_noise = metrics.tremor_and_noise(self.mentor, self.rate_hz)
        #: equal for two transfers that give the same results (method, config, SkillNet's
        #: weights, mentor): a batch runs their windows in one call
        self.batch_key = (type(self), config, _fingerprint(self.model), self.mentor.tobytes())

    def expert_probability(self, window: np.ndarray) -> float:
        """SkillNet's P(expert) of one window (T, 3) m."""
        return float(judge(self.model, _as_batch(window))[0])

    def expert_probabilities(self, windows: np.ndarray) -> np.ndarray:
        """SkillNet's P(expert) (B,) of windows (B, T, 3) m, each exactly as
        :meth:`expert_probability` gives it: one pass per window. (A batched pass costs a
        quarter as much per window, but its float32 rows differ from single passes in the
        last bits, and a guided trial carries that far: through the encoder's 30 um steps,
        a 21 s ``skill`` trial's tracking RMSE moved by 1e-3 relative.)"""
        return np.array([self.expert_probability(window) for window in windows])

    def guide_batch(self, trainees: np.ndarray) -> list[tuple[np.ndarray, float]]:
        """:meth:`guide` of every checked trainee window in ``trainees`` (B, T, 3) m."""
        return [self.guide(trainee) for trainee in trainees]

    def skill_loss(self, features: tuple[torch.Tensor, ...]) -> torch.Tensor:
        """L_skill: sum of Frobenius distances between the mentor's and ``features``' Grams."""
        return sum(
            _frobenius(gram(f) - g) for f, g in zip(features, self.mentor_grams, strict=True)
        )

    def __call__(self, window: np.ndarray) -> TransferResult:
        """Enhance the trainee window ``window`` (T, 3) m."""
        return self.enhance(check_window(window, self.window, "trainee window"))

    def enhance(self, trainee: np.ndarray) -> TransferResult:
        """Enhance a checked trainee window (T, 3) m: the method itself."""
        raise NotImplementedError

    def guide(self, trainee: np.ndarray) -> tuple[np.ndarray, float]:
        """What a guidance policy needs of a checked trainee window (T, 3) m: C (T, 3) m and
        SkillNet's P(expert) of N (the figures of :meth:`enhance`, without those it does not
        need)."""
        result = self.enhance(trainee)
        return result.enhanced, result.expert_before


class PaperTransfer(Transfer):
    """The paper's method, exactly (Sec. II-B): C = N, then ``iterations`` gradient steps on
    alpha L_intention + beta L_skill."""

    config: PaperTransferConfig

    def enhance(self, trainee: np.ndarray) -> TransferResult:
        enhanced, expert_before = self.guide(trainee)
        return TransferResult(
            enhanced=enhanced,
            expert_before=expert_before,
            expert_after=self.expert_probability(enhanced),
            iterations=self.config.iterations,
            stop_reason=STOP_ITERATIONS,
        )

    def guide(self, trainee: np.ndarray) -> tuple[np.ndarray, float]:
        """C after the gradient steps and P(expert) of N; C is not judged again."""
        cfg = self.config
        target = _as_batch(trainee)
        current = target.clone()
        start = None  # the first step's forward pass is N's (C = N)
        for _ in range(cfg.iterations):
            current.requires_grad_(True)
            out = self._forward(current)
            loss = cfg.beta * self.skill_loss(out.features)
            if start is None:  # C = N: L_intention is at its minimum, 0, with gradient 0
                start = out
            elif cfg.intention == "trajectory":
                loss = cfg.alpha * _frobenius(current - target) + loss
            else:
                loss = cfg.alpha * _frobenius(out.latent - start.latent.detach()) + loss
            gradient = _gradient(loss, current)
            current = (current - cfg.step * gradient).detach()
        enhanced = current[0].T.double().numpy()
        if not np.isfinite(enhanced).all():
            raise TransferError(
                "the paper transfer produced a non-finite window (the step is too large for "
                "these units: lower PaperTransferConfig.step)"
            )
        return enhanced, float(start.probs[0, EXPERT].detach())

    @limited()
    def _forward(self, window: torch.Tensor) -> SkillNetOutput:
        """SkillNet's eval-mode pass of ``window`` (1, 3, T), recording gradients."""
        return eval_forward(self.model, window)


class SkillTransfer(Transfer):
    """The product's method: the minimum-jerk window within a growing per-sample deviation
    bound, judged by SkillNet at each bound (see the module docstring)."""

    config: SkillTransferConfig

    def enhance(self, trainee: np.ndarray) -> TransferResult:
        return self.enhance_batch(trainee[None])[0]

    def guide_batch(self, trainees: np.ndarray) -> list[tuple[np.ndarray, float]]:
        return [(r.enhanced, r.expert_before) for r in self.enhance_batch(trainees)]

    def enhance_batch(self, trainees: np.ndarray) -> list[TransferResult]:
        """Enhance checked trainee windows (B, T, 3) m together: every window descends on its
        own bounds and stops on its own, each with the result it has alone (the arithmetic
        is elementwise; the per-window sums and SkillNet run window by window)."""
        cfg, count = self.config, len(trainees)
        trainee_mm = 1e3 * trainees
        jerk = np.array([float(np.sum(np.diff(w, 3, axis=0) ** 2)) for w in trainee_mm])
        jerk[jerk <= 0] = 1.0  # a polynomial of degree < 3: nothing to smooth
        step = jerk / (2 * _JERK_LIPSCHITZ)  # 1 / Lipschitz constant of J's gradient
        skill_scale = None
        if cfg.skill_weight > 0:
            with torch.no_grad():
                losses = [self.skill_loss(self.model(_as_batch(w)).features) for w in trainees]
            skill_scale = np.array([float(loss) or 1.0 for loss in losses])
        goals = [  # tremor and noise energy at or below both N's and the mentor's
            (min(tremor, self.mentor_tremor), min(noise, self.mentor_noise))
            for tremor, noise in (metrics.tremor_and_noise(w, self.rate_hz) for w in trainees)
        ]
        expert_before = self.expert_probabilities(trainees)
        current = trainee_mm.copy()
        expert_now = expert_before.copy()
        reasons, iterations = [STOP_BOUND] * count, np.zeros(count, dtype=int)
        bounds = np.zeros(count)
        active = np.arange(count)  # the windows still descending
        iteration = 0
        for bound_mm in 1e3 * deviation_schedule(cfg):
            x, iteration = self._descend(
                current[active],
                trainee_mm[active],
                jerk[active],
                step[active],
                None if skill_scale is None else skill_scale[active],
                bound_mm,
                iteration,
            )
            current[active], bounds[active], iterations[active] = x, bound_mm, iteration
            enhanced = 1e-3 * x
            expert_now[active] = self.expert_probabilities(enhanced)
            capped = iteration == cfg.max_iterations
            active = self._still_descending(
                active, enhanced, expert_before, expert_now, goals, capped, reasons
            )
            if not active.size:
                break
        return [
            TransferResult(
                enhanced=1e-3 * current[k],
                expert_before=float(expert_before[k]),
                expert_after=float(expert_now[k]),
                iterations=int(iterations[k]),
                stop_reason=reasons[k],
                bound_m=1e-3 * float(bounds[k]),
            )
            for k in range(count)
        ]

    def _still_descending(
        self,
        active: np.ndarray,
        enhanced: np.ndarray,
        expert_before: np.ndarray,
        expert_now: np.ndarray,
        goals: list[tuple[float, float]],
        capped: bool,
        reasons: list[str],
    ) -> np.ndarray:
        """The windows of ``active`` (their C ``enhanced`` (A, T, 3) m) that go on to the next
        bound; each that stops gets its reason in ``reasons``: the target reached, else the
        iteration cap (``capped``)."""
        still = []
        for k, window in zip(active, enhanced, strict=True):
            if self._reached(window, expert_before[k], expert_now[k], goals[k]):
                reasons[k] = STOP_TARGET
            elif capped:
                reasons[k] = STOP_CAP
            else:
                still.append(k)
        return np.array(still, dtype=int)

    def _descend(
        self,
        x: np.ndarray,
        centre: np.ndarray,
        jerk: np.ndarray,
        step: np.ndarray,
        skill_scale: np.ndarray | None,
        bound_mm: float,
        iteration: int,
    ) -> tuple[np.ndarray, int]:
        """``steps_per_bound`` projected gradient steps (fewer at ``max_iterations``) of
        windows ``x`` (A, T, 3) mm in the ball of ``bound_mm`` around ``centre``'s points,
        from step ``iteration`` on; ``jerk`` and ``step`` (A,) are each window's ||D3 N||^2
        and 1 / Lipschitz, ``skill_scale`` (A,) its Gram loss at N (None: no skill term).
        Returns the windows and the steps taken so far. Compiled
        (``kernels.descend``, the same arithmetic) where there is no skill term."""
        cfg = self.config
        count = min(cfg.steps_per_bound, cfg.max_iterations - iteration)
        if skill_scale is None and kernels.enabled():
            for window, middle, norm, size in zip(x, centre, jerk, step, strict=True):
                kernels.descend(window, middle, norm, size, bound_mm, count)
            return x, iteration + count
        for _ in range(count):
            gradient = _jerk_gradient(x) / jerk[:, None, None]
            if skill_scale is not None:
                skill = np.array([self._skill_gradient(w) for w in x])
                gradient += cfg.skill_weight * skill / skill_scale[:, None, None]
            x = _project(x - step[:, None, None] * gradient, centre, bound_mm)
        return x, iteration + count

    def _reached(
        self, window: np.ndarray, expert_before: float, expert_now: float, goals: tuple
    ) -> bool:
        """Whether C ``window`` (T, 3) m meets the target: ``target_gain_pct`` points of
        P(expert) gained, tremor and noise energy within ``goals``."""
        gain = metrics.skill_enhancement(expert_before, expert_now)
        if gain < self.config.target_gain_pct:
            return False
        tremor, noise = metrics.tremor_and_noise(window, self.rate_hz)
        return tremor <= goals[0] and noise <= goals[1]

    def _skill_gradient(self, current_mm: np.ndarray) -> np.ndarray:
        """d L_skill / d C (T, 3), C in mm."""
        current = torch.tensor(current_mm.T[None], dtype=torch.float32, requires_grad=True)
        loss = self.skill_loss(self.model(current * 1e-3).features)
        gradient = _gradient(loss, current)
        return gradient[0].T.double().numpy()


#: config type -> the method it configures
METHODS: dict[type, type[Transfer]] = {
    PaperTransferConfig: PaperTransfer,
    SkillTransferConfig: SkillTransfer,
}


def make_transfer(model: SkillNet, mentor: np.ndarray, config: TransferConfig) -> Transfer:
    """The transfer method that ``config`` configures (paper or skill), ready to call."""
    return METHODS[type(config)](model, mentor, config)


def deviation_schedule(config: SkillTransferConfig) -> np.ndarray:
    """The growing deviation bounds (m) of the ``skill`` method: ``start_deviation_m`` times
    powers of ``bound_growth``, ending exactly at ``max_deviation_m``."""
    start = min(config.start_deviation_m, config.max_deviation_m)
    levels = math.ceil(math.log(config.max_deviation_m / start) / math.log(config.bound_growth))
    bounds = start * config.bound_growth ** np.arange(levels + 1)
    return np.minimum(bounds, config.max_deviation_m)


def _jerk_gradient(x: np.ndarray) -> np.ndarray:
    """Gradient (..., T, 3) of ||D3 x||^2 along the time axis -2: 2 D3^T D3 x."""
    jerk = np.diff(x, 3, axis=-2)
    out = np.zeros_like(x)
    length = jerk.shape[-2]
    for offset, coefficient in enumerate((-1.0, 3.0, -3.0, 1.0)):
        out[..., offset : offset + length, :] += coefficient * jerk
    return 2.0 * out


def _project(x: np.ndarray, centre: np.ndarray, radius: float) -> np.ndarray:
    """``x`` (..., T, 3) with every point moved into the ball of ``radius`` around
    ``centre``'s point."""
    delta = x - centre
    norm = np.sqrt(np.add.reduce(delta * delta, axis=-1, keepdims=True))  # np.linalg.norm's
    scale = np.minimum(1.0, radius / np.maximum(norm, 1e-300))
    return centre + delta * scale


def window_metrics(window: np.ndarray, rate_hz: float, expert_prob: float) -> dict[str, float]:
    """The evaluation measures of one window (T, 3) m: ApEn, tremor and noise energy (band
    RMS, mm), SPARC, LDLJ and SkillNet's expert probability."""
    return {
        "expert_prob": expert_prob,
        "apen": metrics.apen_3d(window),
        "tremor_mm": 1e3 * metrics.tremor_energy(window, rate_hz),
        "noise_mm": 1e3 * metrics.noise_energy(window, rate_hz),
        "sparc": metrics.sparc(window, rate_hz),
        "ldlj": metrics.ldlj(window, rate_hz),
    }


def evaluate(transfer: Transfer, trainee: np.ndarray) -> dict[str, object]:
    """Run ``transfer`` on ``trainee`` (T, 3) m and compare N, C and the zero-phase low-pass of
    N at C's max deviation. Returns the flat figures (``skill_enhancement_pct``,
    ``max_deviation_mm``, ``apen_before`` ...) and the three windows' measures under
    ``"windows"`` (``N``, ``C``, ``lowpass``), plus the enhanced window under ``"enhanced"``."""
    trainee = check_window(trainee, transfer.window, "trainee window")
    result = transfer(trainee)
    rate = transfer.rate_hz
    max_dev, rms_dev = metrics.deviation(result.enhanced, trainee)
    lowpassed, cutoff = metrics.lowpass_at_deviation(trainee, rate, max_dev)
    lowpass_prob = transfer.expert_probability(lowpassed)
    before = window_metrics(trainee, rate, result.expert_before)
    after = window_metrics(result.enhanced, rate, result.expert_after)
    reference = window_metrics(lowpassed, rate, lowpass_prob)
    return {
        "skill_enhancement_pct": result.skill_enhancement_pct,
        "max_deviation_mm": 1e3 * max_dev,
        "rms_deviation_mm": 1e3 * rms_dev,
        "apen_before": before["apen"],
        "apen_after": after["apen"],
        "tremor_before": before["tremor_mm"],
        "tremor_after": after["tremor_mm"],
        "noise_before": before["noise_mm"],
        "noise_after": after["noise_mm"],
        "stop_reason": result.stop_reason,
        "iterations": result.iterations,
        "bound_mm": None if result.bound_m is None else 1e3 * result.bound_m,
        "lowpass_cutoff_hz": cutoff,
        "lowpass_enhancement_pct": metrics.skill_enhancement(result.expert_before, lowpass_prob),
        "windows": {"N": before, "C": after, "lowpass": reference},
        "enhanced": result.enhanced,
        "lowpassed": lowpassed,
    }
