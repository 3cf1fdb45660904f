"""SkillNet's architecture, FFT block, data pipeline and checkpoints (no simulator)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from skillsim.skillnet.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from skillsim.skillnet.data import (
    AXIS_PERMUTATIONS,
    DataError,
    Trial,
    check_positions,
    permute_axes,
    random_rotations,
    read_positions,
    sliding_windows,
    windows_of,
)
from skillsim.skillnet.model import SkillNet, SkillNetConfig, fft_block
from skillsim.skillnet.reference import LogisticRegression, features
from tests.conftest import WINDOW, strict_json


def test_forward_returns_logits_latent_and_the_feature_maps_of_each_block():
    model = SkillNet(SkillNetConfig(latent_dim=16))
    out = model(torch.randn(5, 3, 600) * 1e-3)
    assert out.logits.shape == (5, 2) and out.probs.shape == (5, 2)
    torch.testing.assert_close(out.probs.sum(dim=1), torch.ones(5))
    assert out.latent.shape == (5, 16)
    assert [tuple(f.shape) for f in out.features] == [(5, 4, 600), (5, 4, 600), (5, 8, 300)]
    assert out.spectrum.shape == (5, 3, 600)


def test_architecture_is_the_papers():
    model = SkillNet()
    convs = [m for m in model.modules() if isinstance(m, torch.nn.Conv1d)]
    assert [(c.in_channels, c.out_channels, c.kernel_size[0], c.stride[0]) for c in convs] == [
        (3, 4, 3, 1),
        (4, 4, 3, 1),
        (4, 8, 3, 2),
    ]
    for block in (model.block1, model.block2, model.block3):
        assert [type(m) for m in block] == [torch.nn.BatchNorm1d, torch.nn.Conv1d, torch.nn.ReLU]


def test_residual_adds_block_one_to_block_two():
    model = SkillNet().eval()
    x = torch.randn(2, 3, 600) * 1e-3
    out = model(x)
    f1 = model.block1(out.spectrum)
    torch.testing.assert_close(out.features[1], model.block2(f1) + f1)


def test_the_fft_block_is_differentiable():
    x = (torch.randn(1, 3, 600) * 1e-3).requires_grad_()
    SkillNet()(x).logits[0, 0].backward()
    assert x.grad is not None and torch.isfinite(x.grad).all() and x.grad.abs().sum() > 0


def test_wrong_input_shape_is_a_clear_error():
    with pytest.raises(ValueError, match=r"\(B, 3, 600\)"):
        SkillNet()(torch.zeros(2, 600, 3))


def test_taper_keeps_a_tremor_free_path_out_of_the_high_bins():
    # without a taper the path leaks into the >= 8 Hz bins
    t = np.arange(600) / 30.0
    path = np.stack([0.25 + 0.04 * np.sin(0.3 * t), 0.03 * np.cos(0.21 * t) + 0.002 * t, 0 * t])
    tremor = np.zeros_like(path)
    rng = np.random.default_rng(0)
    for k in range(3):
        tremor[k] = np.sin(2 * np.pi * rng.uniform(8.5, 11.5) * t + rng.uniform(0, 6))
    tremor *= 50e-6 / np.sqrt(np.mean(np.sum(tremor**2, axis=0)))  # 50 um RMS
    freqs = np.fft.fftfreq(600, 1 / 30.0)
    high = np.abs(freqs) >= 8.0

    def high_energy(x: np.ndarray) -> float:
        magnitude = 10 ** fft_block(torch.as_tensor(x[None]), 0.0)[0].numpy()
        return float(np.sum(magnitude[:, high] ** 2))

    assert high_energy(path) < 0.01 * high_energy(tremor)
    # an untapered FFT of the same path would not pass: the leak is real
    raw = np.abs(np.fft.fft(path - path.mean(axis=1, keepdims=True), axis=1)) / 600
    assert np.sum(raw[:, high] ** 2) > high_energy(tremor)


def test_sliding_windows_and_axis_permutations():
    positions = np.arange(3 * 700, dtype=float).reshape(700, 3)
    windows = sliding_windows(positions, WINDOW, 30)
    assert windows.shape == (4, 3, 600)
    np.testing.assert_array_equal(windows[1, :, 0], positions[30])
    permuted = permute_axes(windows)
    assert permuted.shape == (6, 4, 3, 600)
    assert len(set(AXIS_PERMUTATIONS)) == 6
    for k, order in enumerate(AXIS_PERMUTATIONS):
        np.testing.assert_array_equal(permuted[k][:, 0], windows[:, order[0]])


def test_random_rotations_are_rotations():
    r = random_rotations(np.random.default_rng(0), 100)
    np.testing.assert_allclose(
        r @ np.swapaxes(r, 1, 2), np.tile(np.eye(3), (100, 1, 1)), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(r), 1.0)


def test_windows_never_mix_trials_and_keep_subjects():
    rng = np.random.default_rng(0)
    trials = [
        Trial(rng.normal(size=(900, 3)), label=k % 2, subject=f"s{k // 2}", task="t", name=f"n{k}")
        for k in range(4)
    ]
    ws = windows_of(trials, WINDOW, 30)
    assert len(ws.y) == 4 * 11
    assert ws.subjects == ["s0", "s1"]
    for k in range(4):
        assert set(ws.y[ws.trial == k]) == {k % 2}


@pytest.mark.parametrize(
    "array, message",
    [
        (np.zeros((599, 3)), "at least 600"),
        (np.zeros((700, 2)), "T x 3"),
        (np.full((700, 3), np.nan), "not finite"),
        (np.array([["a", "b", "c"]] * 700), "numbers"),
    ],
)
def test_bad_position_arrays_are_refused(array, message):
    with pytest.raises(DataError, match=message):
        check_positions(array, 600, "input")


def test_positions_are_read_from_csv_and_npy(tmp_path):
    data = np.random.default_rng(1).normal(size=(650, 3)) * 1e-3
    np.save(tmp_path / "p.npy", data)
    np.savetxt(tmp_path / "p.csv", data, delimiter=",", header="x,y,z", comments="")
    np.testing.assert_allclose(read_positions(tmp_path / "p.npy", WINDOW), data)
    np.testing.assert_allclose(read_positions(tmp_path / "p.csv", WINDOW), data)
    (tmp_path / "bad.csv").write_text("x,y,z\n1,2\n")
    with pytest.raises(DataError, match=r"bad\.csv"):
        read_positions(tmp_path / "bad.csv", WINDOW)
    (tmp_path / "p.txt").write_text("1,2,3\n")
    with pytest.raises(DataError, match=r"expected a \.csv or \.npy"):
        read_positions(tmp_path / "p.txt", WINDOW)


def test_reference_classifier_separates_a_clear_case():
    rng = np.random.default_rng(2)
    t = np.arange(600) / 30.0
    quiet = 1e-4 * rng.normal(size=(50, 3, 600)) + np.sin(0.5 * t)
    shaky = 1e-3 * rng.normal(size=(50, 3, 600)) + np.sin(0.5 * t)
    f = features(np.concatenate([quiet, shaky]))
    y = np.r_[np.zeros(50), np.ones(50)]
    model = LogisticRegression().fit(f, y)
    assert np.mean((model.predict(f) > 0.5) == y) == 1.0


def test_checkpoint_round_trip_and_its_errors(tmp_path):
    model = SkillNet(SkillNetConfig(latent_dim=8)).eval()
    weights, info = save_checkpoint(model, tmp_path / "net", {"data": {"source": "test"}})
    loaded, meta = load_checkpoint(weights)
    x = torch.randn(2, 3, 600) * 1e-3
    torch.testing.assert_close(loaded(x).logits, model(x).logits)
    assert meta["data"] == {"source": "test"} and "torch" in meta["versions"]

    with pytest.raises(CheckpointError, match="not found"):
        load_checkpoint(tmp_path / "absent.safetensors")
    document = strict_json(info)
    document["model"]["latent_dim"] = 16
    info.write_text(json.dumps(document))
    with pytest.raises(CheckpointError, match="shape"):
        load_checkpoint(weights)
    info.write_text("{not json")
    with pytest.raises(CheckpointError, match="not valid JSON"):
        load_checkpoint(weights)
    info.write_text(json.dumps({**document, "model": {"latent_dim": 8}}))
    weights.write_bytes(b"corrupt" * 10)
    with pytest.raises(CheckpointError, match="corrupt"):
        load_checkpoint(weights)


def test_csv_in_scientific_notation_keeps_its_first_row(tmp_path):
    data = np.random.default_rng(3).normal(size=(600, 3)) * 1e-3
    np.savetxt(tmp_path / "sci.csv", data, delimiter=",")  # 1.234e-03 style, no header
    np.testing.assert_allclose(read_positions(tmp_path / "sci.csv", WINDOW), data)
    (tmp_path / "empty.csv").write_text("x,y,z\n")
    with pytest.raises(DataError, match="at least 600"):
        read_positions(tmp_path / "empty.csv", WINDOW)


def test_a_trial_shorter_than_a_window_is_named():
    short = Trial(np.zeros((100, 3)), label=0, subject="s", task="t", name="too-short")
    with pytest.raises(DataError, match="too-short: 100 samples"):
        windows_of([short], WINDOW)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d, t: d.update(format="other/1"), "format"),
        (lambda d, t: d["model"].update(window=600.0), "model.window"),
        (lambda d, t: d["model"].update(rate_hz=100.0), "rate_hz"),
        (lambda d, t: d.pop("model"), "no 'model' table"),
        (lambda d, t: t.update(extra=torch.zeros(1)), "unexpected"),
        (lambda d, t: t.pop("head.bias"), "missing"),
        (lambda d, t: t.update({"head.bias": torch.full((2,), float("nan"))}), "non-finite"),
        (lambda d, t: t.update({"head.bias": torch.zeros(2, dtype=torch.float64)}), "float64"),
    ],
)
def test_checkpoint_mismatches_are_refused(tmp_path, edit, message):
    from safetensors.torch import load_file, save_file

    weights, info = save_checkpoint(SkillNet().eval(), tmp_path / "net", {})
    document, tensors = strict_json(info), load_file(str(weights))
    edit(document, tensors)
    info.write_text(json.dumps(document))
    save_file(tensors, str(weights))
    with pytest.raises(CheckpointError, match=message):
        load_checkpoint(weights)


def test_checkpoint_without_its_json_and_from_a_folder(tmp_path):
    weights, info = save_checkpoint(SkillNet().eval(), tmp_path / "skillnet", {})
    assert load_checkpoint(tmp_path)[0].config == SkillNetConfig()  # a train --out folder
    info.unlink()
    with pytest.raises(CheckpointError, match=r"skillnet\.json: checkpoint file not found"):
        load_checkpoint(weights)
