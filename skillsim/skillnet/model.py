"""SkillNet (paper Sec. II-A, Fig. 1): an FFT block and a small residual 1-D CNN.

Input: windows of Cartesian positions, (B, 3, N) in metres, N = 600 (20 s at 30 Hz).

FFT block (differentiable, ``torch.fft``): each axis is detrended (least-squares line) and
tapered with a Hann window, then the magnitude of its full N-point FFT is taken (N
coefficients per axis: the paper's "3 x 600 fft coefficients"; the second half mirrors the
first) and put on a log scale, log10(|X| / N + 1e-9 m). The log is needed: the path's
coefficients are ~1e-2 m and tremor's ~1e-5 m, four decades apart; on a linear scale the
first BatchNorm would see only the path. No per-window normalisation: absolute tremor and
noise amplitudes are part of skill. The taper keeps the path out of the high bins
(``tests/test_skillnet_model.py``).

CNN, exactly the paper's: block = BatchNorm -> Conv1d -> ReLU.
block 1: 4 filters, kernel 3, 'same'; block 2: 4 filters, kernel 3, 'same', plus the residual
(block 1's output is added to block 2's); block 3: 8 filters, kernel 3, stride 2 (padding 1:
300 outputs for N = 600); a dense layer to the latent f in R^m, and a fully connected layer to
2 logits (expert, novice). The paper names no activation for f; ours is a ReLU.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable

import numpy as np
import torch
from torch import nn

from skillsim.config import bounded, check_bounds, require
from skillsim.skillnet.threads import limited

EXPERT, NOVICE = 0, 1  # class indices of the logits


@dataclasses.dataclass(frozen=True)
class SkillNetConfig:
    """Architecture of SkillNet; saved with every checkpoint."""

    #: samples per window (N)
    window: int = bounded(600, 8, 20000, "samples")
    #: sampling rate of the windows
    rate_hz: float = 30.0
    #: x, y, z
    channels: int = 3
    #: m, size of the latent feature vector f
    latent_dim: int = bounded(32, 1, 4096)
    #: added to |X| / N before the log
    log_floor_m: float = bounded(1e-9, 0.0, 1e-3, "m", above=True, below=True)

    def __post_init__(self) -> None:
        check_bounds(self)
        require(
            self.rate_hz == 30.0, "rate_hz", "30 Hz (the rate SkillNet is built for)", self.rate_hz
        )
        require(self.channels == 3, "channels", "3 (x, y, z)", self.channels)


@dataclasses.dataclass
class SkillNetOutput:
    """What one forward pass returns.

    Attributes:
        logits: (B, 2), expert then novice. probs: (B, 2), softmax of the logits.
        latent: (B, m), the latent feature vector f.
        features: feature maps of blocks 1, 2 (after the residual add) and 3:
            (B, 4, N), (B, 4, N), (B, 8, ceil(N / 2)).
        spectrum: (B, 3, N), the FFT block's output (log10 magnitude).
    """

    logits: torch.Tensor
    probs: torch.Tensor
    latent: torch.Tensor
    features: tuple[torch.Tensor, torch.Tensor, torch.Tensor]
    spectrum: torch.Tensor

    @property
    def expert_prob(self) -> torch.Tensor:
        """(B,) probability that each window is expert."""
        return self.probs[:, EXPERT]


def fft_block(x: torch.Tensor, floor: float = 1e-9) -> torch.Tensor:
    """Log10 magnitude of the full FFT of detrended, Hann-tapered windows.

    Args:
        x: (B, C, N) positions, m.
    Returns:
        (B, C, N), log10(|FFT| / N + floor).
    """
    n = x.shape[-1]
    t, t_squares, window = _fft_constants(n, x.dtype, x.device)
    centred = x - x.mean(dim=-1, keepdim=True)
    slope = (centred * t).sum(dim=-1, keepdim=True) / t_squares
    detrended = centred - slope * t
    magnitude = torch.fft.fft(detrended * window, dim=-1).abs() / n
    return torch.log10(magnitude + floor)


@functools.cache
def _fft_constants(
    n: int, dtype: torch.dtype, device: torch.device
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The FFT block's fixed tensors for windows of ``n`` samples: the time axis t in [-1, 1]
    (n,), sum(t^2) and the Hann taper (n,). Built once (a guided run calls SkillNet thousands
    of times)."""
    t = torch.linspace(-1.0, 1.0, n, dtype=dtype, device=device)
    window = torch.hann_window(n, periodic=False, dtype=dtype, device=device)
    return t, (t * t).sum(), window


def _block(in_channels: int, out_channels: int, stride: int = 1) -> nn.Sequential:
    """BatchNorm -> Conv1d (kernel 3) -> ReLU; 'same' padding for stride 1."""
    return nn.Sequential(
        nn.BatchNorm1d(in_channels),
        nn.Conv1d(in_channels, out_channels, kernel_size=3, stride=stride, padding=1),
        nn.ReLU(),
    )


class SkillNet(nn.Module):
    """The paper's skill classifier; see the module docstring."""

    def __init__(self, config: SkillNetConfig | None = None) -> None:
        super().__init__()
        self.config = config or SkillNetConfig()
        c = self.config
        self.block1 = _block(c.channels, 4)
        self.block2 = _block(4, 4)
        self.block3 = _block(4, 8, stride=2)
        reduced = (c.window + 1) // 2
        self.dense = nn.Linear(8 * reduced, c.latent_dim)
        self.head = nn.Linear(c.latent_dim, 2)

    @limited()
    def forward(self, x: torch.Tensor) -> SkillNetOutput:
        """Classify windows ``x`` (B, 3, N) of positions in metres (on
        :func:`~skillsim.skillnet.threads.count` threads)."""
        c = self.config
        if x.dim() != 3 or x.shape[1] != c.channels or x.shape[2] != c.window:
            raise ValueError(
                f"SkillNet expects windows of shape (B, {c.channels}, {c.window}), "
                f"got {tuple(x.shape)}"
            )
        return self.layers(x, _call, _call)

    def layers(
        self,
        x: torch.Tensor,
        block: Callable[[nn.Sequential, torch.Tensor], torch.Tensor],
        linear: Callable[[nn.Linear, torch.Tensor], torch.Tensor],
    ) -> SkillNetOutput:
        """The network on windows ``x`` (B, 3, N) m, each BatchNorm -> Conv1d -> ReLU block
        applied by ``block(layers, h)`` and each dense layer by ``linear(layer, h)`` (the
        modules themselves in :meth:`forward`, torch's functional ops in
        :func:`eval_forward`)."""
        spectrum = fft_block(x, self.config.log_floor_m)
        f1 = block(self.block1, spectrum)
        f2 = block(self.block2, f1) + f1
        f3 = block(self.block3, f2)
        latent = torch.relu(linear(self.dense, f3.flatten(1)))
        logits = linear(self.head, latent)
        return SkillNetOutput(
            logits=logits,
            probs=torch.softmax(logits, dim=-1),
            latent=latent,
            features=(f1, f2, f3),
            spectrum=spectrum,
        )


def _call(layer: nn.Module, h: torch.Tensor) -> torch.Tensor:
    """``layer(h)``: a module applied as it is."""
    return layer(h)


@limited()
def judge(model: SkillNet, x: torch.Tensor) -> torch.Tensor:
    """P(expert) (B,) of windows ``x`` (B, 3, N) m in eval mode (:func:`eval_forward`, no
    gradients). One window gives ``model(x)``'s P(expert) bit for bit; in a batch of
    several, the float32 reductions of the FFT block, the convolutions and the dense layers
    block the batch, so a row may differ from its window's own pass in the last bits."""
    with torch.no_grad():
        return eval_forward(model, x).expert_prob


def eval_forward(model: SkillNet, x: torch.Tensor) -> SkillNetOutput:
    """``model(x)`` for a model in eval mode, with torch's functional ops called directly:
    the same kernels in the same order, without ``nn.Module``'s dispatch (a guided run
    passes thousands of windows). Records gradients where the caller does; the caller
    chooses the threads (``threads.limited``)."""
    return model.layers(x, _eval_block, _eval_linear)


def _eval_linear(layer: nn.Linear, h: torch.Tensor) -> torch.Tensor:
    """A dense layer on ``h``, functionally."""
    return nn.functional.linear(h, layer.weight, layer.bias)


def _eval_block(layers: nn.Sequential, h: torch.Tensor) -> torch.Tensor:
    """An eval-mode BatchNorm -> Conv1d -> ReLU block on ``h``, functionally."""
    norm, conv, _ = layers
    if norm.training:
        raise RuntimeError("judge() runs SkillNet in eval mode: call model.eval() first")
    h = nn.functional.batch_norm(
        h, norm.running_mean, norm.running_var, norm.weight, norm.bias, False, 0.0, norm.eps
    )
    return torch.relu(nn.functional.conv1d(h, conv.weight, conv.bias, conv.stride, conv.padding))


def expert_probability(model: SkillNet, x: np.ndarray, batch: int = 512) -> np.ndarray:
    """P(expert) (W,) of windows ``x`` (W, 3, N) in m, in eval mode."""
    return expert_scores(model, x, batch)[0]


def expert_scores(
    model: SkillNet, x: np.ndarray, batch: int = 512
) -> tuple[np.ndarray, np.ndarray]:
    """P(expert) and its log-odds ln(P / (1 - P)) = z_expert - z_novice (W,) each, of
    windows ``x`` (W, 3, N) in m, from one eval-mode pass. The log-odds keep telling windows
    apart where P is flat near 0 or 1."""
    model.eval()
    probs, logits = [], []
    with torch.no_grad():
        for start in range(0, len(x), batch):
            chunk = torch.as_tensor(
                np.ascontiguousarray(x[start : start + batch]), dtype=torch.float32
            )
            out = model(chunk)
            probs.append(out.expert_prob.numpy())
            logits.append((out.logits[:, EXPERT] - out.logits[:, 1 - EXPERT]).numpy())
    if not probs:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(probs), np.concatenate(logits)
