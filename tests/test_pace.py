"""Self-paced trials (`--pace self`): the target's time law, the trainee's speed-accuracy
trade-off, task time by hand and with practice."""

from __future__ import annotations

import numpy as np
import pytest

from skillsim import pace, scenario
from skillsim.course import LearnerCourse
from skillsim.protocol import Block, Group, Population, Protocol
from skillsim.session import trial_config
from tests.conftest import run_cli, strict_json


def test_a_self_paced_target_rests_at_the_end_and_a_paced_one_keeps_its_clock():
    paced = scenario.load("squiggly")
    own = paced.with_pace("self").retimed(5.0)
    assert own.timing.duration_s == pytest.approx(15.0)
    after = np.array([15.0, 16.0, 30.0])
    assert np.allclose(own.target(after), own.end_point)
    # the paced target goes on tracing the path, its clock unchanged by the new keys
    assert not np.allclose(paced.target(np.array([61.0, 70.0])), paced.end_point)
    closed = scenario.load("circle").with_pace("self").retimed(4.0)
    end = closed.timing.duration_s + 1.0
    speed = np.linalg.norm(np.diff(closed.target(np.linspace(0, end, 1301)), axis=0), axis=1)
    assert speed[0] < 1e-6 and speed[-1] == 0  # all its laps as one movement from rest to rest


def test_error_grows_with_speed_and_a_novice_chooses_a_slower_lap_than_an_expert():
    task = scenario.load("squiggly").with_pace("self")
    paces = {hand: pace.choose(trial_config(task, hand, seed=1)) for hand in ("expert", "novice")}
    for chosen in paces.values():  # Schmidt's law: the error rises with the mean speed
        assert chosen.pilot_errors_m[1] > chosen.pilot_errors_m[0] and chosen.slope_s > 0
    assert paces["novice"].sigma_m > paces["expert"].sigma_m
    assert paces["novice"].lap_s > 1.5 * paces["expert"].lap_s
    # the chosen speed keeps the error line at a quarter of the path's width
    for chosen in paces.values():
        line = chosen.sigma_m + chosen.slope_s * chosen.speed_m_s
        limited = chosen.lap_s in (pytest.approx(2.0), pytest.approx(40.0))
        assert limited or line == pytest.approx(task.timing.width_m / 4, rel=1e-6)


def test_run_pace_self_measures_the_task_time(tmp_path, capsys):
    times = {}
    for hand in ("expert", "novice"):
        path = tmp_path / f"{hand}.json"
        args = ["run", "--scenario", "squiggly", "--hand", hand, "--guidance", "none",
                "--pace", "self", "--seed", "2", "--json", str(path)]  # fmt: skip
        code, out, _ = run_cli(args, capsys)
        assert code == 0 and "task time" in out
        data = strict_json(path)
        assert data["config"]["scenario"]["timing"]["pace"] == "self"
        laps_s = data["config"]["scenario"]["timing"]["duration_s"]
        assert 0.9 * laps_s < data["task_time_s"] <= data["sim_seconds"]  # the end zone: W/2
        times[hand] = data["task_time_s"]
    assert times["novice"] > 1.5 * times["expert"]


def test_pace_self_with_a_duration_is_one_clear_error(capsys):
    code, _, err = run_cli(["run", "--pace", "self", "--duration", "10"], capsys)
    assert code == 2 and "--duration" in err and "self-paced" in err


def test_a_self_paced_course_measures_task_time_that_falls_with_practice():
    blocks = (
        Block("pre", 1, test=True, pace="self"),
        Block("practice", 6, pace="self"),
        Block("post", 1, test=True, pace="self"),
    )
    protocol = Protocol(
        "self-paced",
        (Group("unguided", blocks),),
        population=Population("novice", 1),
    )
    rows = LearnerCourse(protocol, protocol.groups[0], 0).run()
    times = [row["task_time_s"] for row in rows]
    assert all(t is not None and t > 0 for t in times)
    assert times[-1] < times[0]
