"""Runs that end early and input that cannot be right: diverged runs and failing user policies
keep their samples and say so in one line; absurd positions are rejected; every command
checks all its arguments before it creates anything; fuzzed scenario files and hand
parameters raise nothing but our one-line error."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import hypothesis.strategies as st
import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings

from skillsim import scenario as scenario_mod
from skillsim.config import SkillsimError
from skillsim.policy import GuidancePolicy
from skillsim.session import Session
from skillsim.trainee import PROFILES
from tests.conftest import MAX_FORCE_N, entity_rows, run_cli, session_config, strict_json


def push_hard(observation):
    """A user's policy that pushes the stylus away at the device's force limit."""
    return np.full(3, MAX_FORCE_N)


def fails_after_a_second(observation):
    """A user's policy with a bug that shows after 1 s."""
    if observation.time >= 1.0:
        raise ValueError("the gain table ran out")  # the line the error must name
    return np.zeros(3)


RAISE_LINE = fails_after_a_second.__code__.co_firstlineno + 3


class BrokenAtBuild(GuidancePolicy):
    def __init__(self, config):
        raise KeyError("stiffness")


def test_a_diverged_run_writes_its_json_and_recording_and_exits_1(tmp_path, capsys):
    json_path, rrd = tmp_path / "d.json", tmp_path / "d.rrd"
    args = ["run", "--duration", "10", "--guidance", "tests.test_reliability:push_hard",
            "--json", str(json_path), "--record", str(rrd)]  # fmt: skip
    code, _, err = run_cli(args, capsys)
    assert code == 1
    assert err.strip().splitlines()[-1].startswith("skillsim: error: simulation diverged")
    data = strict_json(json_path)
    assert data["diverged"] is True and data["interrupted"] is False
    assert "simulation diverged" in data["message"]
    assert 0 < data["samples"] < 300 and data["peak_force_n"] <= MAX_FORCE_N + 1e-9
    assert entity_rows(rrd)["/world/stylus/measured"][False] == data["samples"]


def test_a_users_policy_that_raises_stops_like_a_divergence_with_its_file_and_line(
    tmp_path, capsys
):
    json_path, rrd = tmp_path / "u.json", tmp_path / "u.rrd"
    name = "tests.test_reliability:fails_after_a_second"
    args = ["run", "--duration", "5", "--guidance", name, "--json", str(json_path),
            "--record", str(rrd)]  # fmt: skip
    code, out, err = run_cli(args, capsys)
    assert code == 1
    line = err.strip().splitlines()[-1]
    assert "Traceback" not in err + out
    assert line.startswith(f"skillsim: error: guidance {name!r} failed at t = 1.000 s")
    assert "ValueError: the gain table ran out" in line
    assert f"{Path(__file__).resolve()}:{RAISE_LINE}" in line
    data = strict_json(json_path)
    assert data["diverged"] is True and data["samples"] == 30
    verify = subprocess.run(
        [str(Path(sys.executable).with_name("rerun")), "rrd", "verify", str(rrd)],
        capture_output=True,
    )
    assert verify.returncode == 0, verify.stderr


def test_skillsim_debug_shows_the_whole_traceback(capsys, monkeypatch):
    monkeypatch.setenv("SKILLSIM_DEBUG", "1")
    args = ["run", "--duration", "2", "--guidance", "tests.test_reliability:fails_after_a_second"]
    code, _, err = run_cli(args, capsys)
    assert code == 1
    assert "Traceback" in err and 'raise ValueError("the gain table ran out")' in err


def test_a_users_policy_class_that_fails_to_build_is_a_one_line_input_error(tmp_path, capsys):
    args = ["run", "--guidance", "tests.test_reliability:BrokenAtBuild",
            "--json", str(tmp_path / "x.json")]  # fmt: skip
    code, _, err = run_cli(args, capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "building it raised KeyError: 'stiffness'" in err and "test_reliability.py:" in err
    assert list(tmp_path.iterdir()) == []


def test_a_policy_error_of_ours_is_not_dressed_up_as_the_users():
    class Buggy(GuidancePolicy):
        def command(self, observation):
            raise ZeroDivisionError("a bug")

    with pytest.raises(ZeroDivisionError):  # a policy passed in code: its error as it is
        Session(session_config(duration=1.0), Buggy()).run()


@pytest.mark.parametrize(
    ("rows", "needle"),
    [
        ({5: [1e300, 0.0, 0.0]}, "row 6 is [1e+300, 0.0, 0.0] m, outside the ±1 m"),
        ({0: [250.0, 0.0, -60.0]}, "row 1 is [250.0, 0.0, -60.0] m"),  # a file in mm
        ({100: [0.6, 0.3, 0.4]}, "rows 100 to 101 move"),  # one glitched sample
    ],
)
def test_physically_absurd_positions_are_rejected_naming_file_and_row(
    tmp_path, capsys, rows, needle
):
    positions = np.column_stack(
        [0.25 + 0.01 * np.sin(np.arange(700) / 30), np.zeros(700), np.full(700, -0.06)]
    )
    for row, value in rows.items():
        positions[row] = value
    path = tmp_path / "trial.csv"
    np.savetxt(path, positions, delimiter=",", header="x,y,z", comments="")
    out_json = tmp_path / "a.json"
    for args in (["assess", str(path), "--json", str(out_json)],
                 ["transfer", "--mentor", str(path), "--json", str(out_json)]):  # fmt: skip
        code, _, err = run_cli(args, capsys)
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        assert str(path) in err and needle in err
        assert not out_json.exists()


@pytest.mark.parametrize(
    "args",
    [
        ["compare", "--policies", "none,none"],
        ["compare", "--hands", "left,middle"],
        ["compare", "--policies", "nonsense"],
        ["reproduce", "--weights", "gone.safetensors"],
        ["train", "--data", "jigsaws:nowhere", "--columns", "1,2"],
        ["train", "--data", "elsewhere"],
    ],
    ids=["repeated policy", "unknown hand", "unknown policy", "weights", "columns", "data"],
)
def test_every_command_checks_its_arguments_before_creating_its_folder(tmp_path, capsys, args):
    out = tmp_path / "new" / "folder"
    code, _, err = run_cli([*args, "--out", str(out)], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "new").exists()


# --- fuzzing --------------------------------------------------------------------------------

#: keys a scenario file may have (to reach deep into the loader) and some it may not
KEYS = ["scenario", "path", "placement", "hand", "description", "duration_s", "laps", "kind",
        "radius", "length", "amplitude", "waves", "center", "plane", "size", "loops", "stitches",
        "rings", *PROFILES["right"].__dataclass_fields__, "bogus"]  # fmt: skip
SCALARS = (
    st.integers(-(10**6), 10**6)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.booleans()
    | st.sampled_from(
        [
            "squiggly",
            "circle",
            "figure8",
            "suturing",
            "needle_passing",
            "horizontal",
            "frontal",
            "sagittal",
            "",
        ]
    )
    | st.text(max_size=8)
)
VALUES = st.recursive(
    SCALARS,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.sampled_from(KEYS), inner),
    max_leaves=12,
)
DOCUMENTS = st.dictionaries(
    st.sampled_from(KEYS) | st.text(min_size=1, max_size=6),
    st.dictionaries(st.sampled_from(KEYS), VALUES, max_size=6) | SCALARS,
    max_size=5,
)


def valid_base() -> dict:
    return tomllib.loads((scenario_mod.scenarios_dir() / "circle.toml").read_text())


@settings(
    max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    document=DOCUMENTS,
    base=st.booleans(),
    edits=st.lists(
        st.tuples(st.sampled_from(["scenario", "path", "placement", "hand"]),
                  st.sampled_from(KEYS), VALUES),
        max_size=3,
    ),
)  # fmt: skip
def test_random_scenario_files_raise_only_our_one_line_error(tmp_path, document, base, edits):
    """A random document, or a valid file with random tables and random values set in it
    (which reaches every field's check)."""
    if base:
        document = {**valid_base(), **document}
        for table, key, value in edits:
            if not isinstance(document.get(table), dict):
                document[table] = {}
            document[table][key] = value
    path = tmp_path / "fuzz.toml"
    path.write_text(tomli_w.dumps(document))
    try:
        scenario_mod.load(str(path))
    except SkillsimError as exc:
        assert "\n" not in str(exc) and str(exc)


@settings(max_examples=150, deadline=None)
@given(
    key=st.sampled_from([*PROFILES["right"].__dataclass_fields__, "bogus", "", " mass_kg"]),
    value=st.floats(allow_nan=True, allow_infinity=True).map(repr) | st.text(max_size=10),
    hand=st.sampled_from(sorted(PROFILES)),
)
def test_random_hand_parameters_raise_only_our_one_line_error(key, value, hand):
    from skillsim.trainee import hand_overrides

    try:
        hand_overrides(PROFILES[hand], {}, (f"{key}={value}",))
    except SkillsimError as exc:
        assert "\n" not in str(exc) and str(exc)
