"""`skillsim train` and `skillsim assess` end to end, and their bad-input errors."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from skillsim.skillnet.checkpoint import DEFAULT_WEIGHTS, load_checkpoint
from tests.conftest import run_cli, strict_json


def write_jigsaws(root, users=("B", "C", "D", "E"), experts=("D", "E"), rows=700, reps=2):
    """A small task folder in the exact JIGSAWS layout; experts move with less jitter."""
    task = root / "Knot_Tying"
    (task / "kinematics" / "AllGestures").mkdir(parents=True)
    rng = np.random.default_rng(0)
    meta = []
    t = np.arange(rows) / 30.0
    for user in users:
        for rep in range(1, reps + 1):
            name = f"Knot_Tying_{user}{rep:03d}"
            skill = "E" if user in experts else "N"
            meta.append(f"{name}\t\t{skill}\t20\t3\t3\t3\t4\t3\t4")
            table = rng.normal(size=(rows, 76))
            jitter = 1e-4 if skill == "E" else 1e-3
            path = np.stack([0.02 * np.sin(0.4 * t), 0.02 * np.cos(0.3 * t), 0.01 * t / t[-1]], 1)
            table[:, 19:22] = path + jitter * rng.normal(size=(rows, 3))
            np.savetxt(task / "kinematics" / "AllGestures" / f"{name}.txt", table, fmt="%.6f")
    (task / "meta_file_Knot_Tying.txt").write_text("\n".join(meta) + "\n")
    return task


def test_train_on_jigsaws_layout_with_louo_writes_a_loadable_checkpoint(tmp_path, capsys):
    data = write_jigsaws(tmp_path / "JIGSAWS")
    out = tmp_path / "run"
    args = ["train", "--data", f"jigsaws:{data}", "--split", "louo", "--epochs", "2",
            "--out", str(out), "--report"]  # fmt: skip
    code, stdout, stderr = run_cli(args, capsys)
    assert code == 0, stderr
    assert "reference" in stdout
    meta = strict_json(out / "skillnet.json")
    assert [f["fold"] for f in meta["metrics"]["folds"]] == [f"user {u}" for u in "BCDE"]
    assert meta["data"]["split"] == "louo" and meta["data"]["all"]["subjects"] == 4
    assert {"torch", "numpy", "skillsim"} <= set(meta["versions"])
    assert meta["train"]["epochs"] == 2
    model, _ = load_checkpoint(out / "skillnet.safetensors")
    assert model.config.window == 600


def test_train_loso_folds_by_repetition(tmp_path, capsys):
    data = write_jigsaws(tmp_path / "J", reps=3)
    out = tmp_path / "loso"
    args = [
        "train",
        "--data",
        f"jigsaws:{data}",
        "--split",
        "loso",
        "--epochs",
        "1",
        "--out",
        str(out),
    ]
    assert run_cli(args, capsys)[0] == 0
    meta = strict_json(out / "skillnet.json")
    # each fold tests on one repetition and validates on the last remaining one
    assert [f["fold"] for f in meta["metrics"]["folds"]] == [f"supertrial {k}" for k in (1, 2, 3)]


def test_jigsaws_folds_need_a_group_left_for_validation(tmp_path, capsys):
    data = write_jigsaws(tmp_path / "J", reps=2)
    args = ["train", "--data", f"jigsaws:{data}", "--split", "loso", "--out", str(tmp_path / "o")]
    code, _, err = run_cli(args, capsys)
    assert code == 2 and "at least 3 supertrials" in err
    assert not (tmp_path / "o").exists()  # a failed run leaves no output folder


def test_jigsaws_data_needs_both_classes(tmp_path, capsys):
    data = write_jigsaws(tmp_path / "J", experts=())
    code, _, err = run_cli(
        ["train", "--data", f"jigsaws:{data}", "--out", str(tmp_path / "o")], capsys
    )
    assert code == 2 and "both expert and novice" in err


def test_training_is_deterministic_with_the_seed(tmp_path):
    from skillsim.skillnet.data import read_jigsaws
    from skillsim.skillnet.train import TrainConfig, train

    trials = read_jigsaws(write_jigsaws(tmp_path / "J", reps=3))
    fit = [t for t in trials if t.repetition < 3]
    val = [t for t in trials if t.repetition == 3]
    config = TrainConfig(epochs=2, seed=4)
    first = train(fit, val, config=config, disjoint_by="name")[0].state_dict()
    second = train(fit, val, config=config, disjoint_by="name")[0].state_dict()
    other = train(fit, val, config=TrainConfig(epochs=2, seed=5), disjoint_by="name")[
        0
    ].state_dict()
    assert all(torch.equal(first[k], second[k]) for k in first)
    assert not all(torch.equal(first[k], other[k]) for k in first)


@pytest.mark.slow
def test_train_on_a_small_synthetic_cohort(tmp_path, capsys):
    out = tmp_path / "synthetic"
    args = ["train", "--subjects", "4", "--test-subjects", "2", "--epochs", "1", "--out", str(out)]
    code, _, stderr = run_cli(args, capsys)
    assert code == 0, stderr
    meta = strict_json(out / "skillnet.json")
    assert meta["data"]["train"]["subjects"] == 8 and meta["data"]["test"]["subjects"] == 4
    assert meta["data"]["train"]["tasks"] == ["circle", "figure8", "needle_passing", "suturing"]
    assert 0.0 <= meta["metrics"]["skillnet"]["window_accuracy"] <= 1.0


def test_the_shipped_checkpoint_loads_and_documents_its_training():
    _, meta = load_checkpoint(DEFAULT_WEIGHTS)
    assert meta["data"]["source"] == "synthetic"
    assert meta["data"]["test"]["subjects"] == 200
    assert meta["command"].startswith("skillsim train")
    assert (
        meta["metrics"]["skillnet"]["window_accuracy"]
        >= meta["metrics"]["reference"]["window_accuracy"]
    )


def test_assess_a_simulated_trial_writes_the_documented_json(tmp_path, capsys):
    path = tmp_path / "assess.json"
    args = [
        "assess",
        "--scenario",
        "circle",
        "--hand",
        "left",
        "--duration",
        "45",
        "--json",
        str(path),
    ]
    code, stdout, _ = run_cli(args, capsys)
    assert code == 0 and "overall" in stdout
    result = strict_json(path)
    assert len(result["windows"]) == 2  # back-to-back 20 s windows of a 45 s trial
    assert result["expert_prob"] == pytest.approx(
        np.mean([w["expert_prob"] for w in result["windows"]])
    )
    assert result["windows"][1]["start_s"] == 20.0


def test_assess_a_file(tmp_path, capsys):
    positions = np.random.default_rng(0).normal(size=(900, 3)) * 1e-4 + [0.25, 0.0, -0.06]
    np.save(tmp_path / "trial.npy", positions)
    path = tmp_path / "out.json"
    args = ["assess", str(tmp_path / "trial.npy"), "--stride", "300", "--json", str(path)]
    assert run_cli(args, capsys)[0] == 0
    assert len(strict_json(path)["windows"]) == 2


@pytest.mark.parametrize(
    "content, needle",
    [
        (np.zeros((599, 3)), "at least 600"),
        (np.zeros((700, 4)), "T x 3"),
        (np.full((700, 3), np.inf), "not finite"),
        ("x,y,z\n1,2,three\n", "cannot read numbers"),
        (None, "file not found"),
        ("WEIGHTS_MISSING", "checkpoint file not found"),
        ("WEIGHTS_CORRUPT", "corrupt weights"),
    ],
)
def test_assess_bad_input_is_one_line_and_exit_2(tmp_path, capsys, content, needle):
    weights = []
    if isinstance(content, np.ndarray):
        np.save(tmp_path / "in.npy", content)
        target = tmp_path / "in.npy"
    elif content in ("WEIGHTS_MISSING", "WEIGHTS_CORRUPT"):
        np.save(tmp_path / "in.npy", np.zeros((700, 3)))
        target = tmp_path / "in.npy"
        fake = tmp_path / "net.safetensors"
        if content == "WEIGHTS_CORRUPT":
            fake.write_bytes(b"not a safetensors file")
            (tmp_path / "net.json").write_text(DEFAULT_WEIGHTS.with_suffix(".json").read_text())
        weights = ["--weights", str(fake)]
    elif content is None:
        target = tmp_path / "absent.csv"
    else:
        target = tmp_path / "in.csv"
        target.write_text(content)
    code, out, err = run_cli(["assess", str(target), *weights], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], err
    assert "Traceback" not in out + err


def test_assess_takes_a_file_or_a_scenario_not_both(tmp_path, capsys):
    np.save(tmp_path / "in.npy", np.zeros((700, 3)))
    code, _, err = run_cli(["assess", str(tmp_path / "in.npy"), "--scenario", "circle"], capsys)
    assert code == 2 and "not both" in err
