"""The JIGSAWS reader on files in the exact JIGSAWS layout, and the LOUO / LOSO splits."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from skillsim.skillnet.data import DataError, loso_folds, louo_folds, read_jigsaws
from skillsim.skillnet.model import EXPERT, NOVICE

FIXTURE = Path(__file__).parent / "fixtures" / "jigsaws"


def test_reader_keeps_experts_and_novices_and_takes_the_master_right_tool_tip():
    trials = read_jigsaws(FIXTURE)
    assert sorted(t.name for t in trials) == ["Suturing_B001", "Suturing_B002", "Suturing_E001"]
    labels = {t.name: t.label for t in trials}
    assert labels == {"Suturing_B001": NOVICE, "Suturing_B002": NOVICE, "Suturing_E001": EXPERT}
    first = next(t for t in trials if t.name == "Suturing_B001")
    assert (first.subject, first.repetition, first.task) == ("B", 1, "Suturing")
    np.testing.assert_allclose(first.positions[:, 0], 0.1 + 0.01 * np.arange(5))
    np.testing.assert_allclose(first.positions[:, 2], 0.03 + 0.001 * np.arange(5))


def test_other_columns_can_be_chosen():
    trials = read_jigsaws(FIXTURE / "Suturing", columns=(1, 2, 3))
    first = next(t for t in trials if t.name == "Suturing_B001")
    assert not np.allclose(first.positions[:, 0], 0.1 + 0.01 * np.arange(5))


def copy_fixture(tmp_path: Path) -> Path:
    target = tmp_path / "Suturing"
    shutil.copytree(FIXTURE / "Suturing", target)
    return target


def kinematics(task: Path, name: str) -> Path:
    return task / "kinematics" / "AllGestures" / f"{name}.txt"


def set_field(path: Path, line: int, column: int, value: str) -> None:
    """Replace field ``column`` (zero-based) of line ``line`` (zero-based) of a data file."""
    lines = path.read_text().splitlines()
    fields = lines[line].split()
    fields[column] = value
    lines[line] = " ".join(fields)
    path.write_text("\n".join(lines) + "\n")


def test_wrong_column_count_names_file_and_line(tmp_path):
    task = copy_fixture(tmp_path)
    path = kinematics(task, "Suturing_E001")
    lines = path.read_text().splitlines()
    lines[2] = " ".join(lines[2].split()[:75])
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataError, match=r"Suturing_E001\.txt:3: expected 76 columns, got 75"):
        read_jigsaws(task)


def test_non_numeric_field_names_file_and_line(tmp_path):
    task = copy_fixture(tmp_path)
    set_field(kinematics(task, "Suturing_B002"), 3, 20, "oops")
    with pytest.raises(DataError, match=r"Suturing_B002\.txt:4: non-numeric"):
        read_jigsaws(task)


def test_unknown_trial_in_the_meta_file_is_an_error(tmp_path):
    task = copy_fixture(tmp_path)
    meta = task / "meta_file_Suturing.txt"
    meta.write_text(meta.read_text() + "Suturing_H005\t\tE\t20\t3\t3\t3\t3\t3\t5\n")
    with pytest.raises(DataError, match="Suturing_H005"):
        read_jigsaws(task)


def test_bad_skill_letter_names_the_meta_line(tmp_path):
    task = copy_fixture(tmp_path)
    meta = task / "meta_file_Suturing.txt"
    lines = meta.read_text().splitlines()
    lines[1] = lines[1].replace("\tI\t", "\tX\t")
    meta.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataError, match=r"meta_file_Suturing\.txt:2"):
        read_jigsaws(task)


def test_missing_folder_and_missing_meta(tmp_path):
    with pytest.raises(DataError, match="not a folder"):
        read_jigsaws(tmp_path / "nowhere")
    with pytest.raises(DataError, match="no JIGSAWS task folder"):
        read_jigsaws(tmp_path)


def test_louo_and_loso_folds_hold_out_whole_users_and_repetitions():
    trials = read_jigsaws(FIXTURE)
    louo = louo_folds(trials)
    assert [name for name, *_ in louo] == ["user B", "user E"]
    for _, train, test in louo:
        assert {trials[i].subject for i in train}.isdisjoint({trials[i].subject for i in test})
        assert sorted(train + test) == list(range(len(trials)))
    loso = loso_folds(trials)
    assert [name for name, *_ in loso] == ["supertrial 1", "supertrial 2"]
    for _, train, test in loso:
        assert {trials[i].repetition for i in train}.isdisjoint(
            {trials[i].repetition for i in test}
        )


def test_duplicate_meta_entries_nan_positions_and_bad_names_are_errors(tmp_path):
    task = copy_fixture(tmp_path)
    meta = task / "meta_file_Suturing.txt"
    original = meta.read_text()
    meta.write_text(original + original.splitlines()[0] + "\n")
    with pytest.raises(
        DataError, match=r"meta_file_Suturing\.txt:5: trial 'Suturing_B001' is listed twice"
    ):
        read_jigsaws(task)
    meta.write_text(original)
    set_field(kinematics(task, "Suturing_E001"), 1, 20, "nan")
    with pytest.raises(DataError, match=r"Suturing_E001\.txt:2: non-finite"):
        read_jigsaws(task)
