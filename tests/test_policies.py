"""Every guidance policy in the closed loop; the classic baselines do what they are for;
user policies load; `skillsim compare` writes its files."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from skillsim.config import ConfigError
from skillsim.guidance import bandpass_coefficients
from skillsim.jobs import Backend
from skillsim.policy import GUIDANCE, ForceCommand, GuidanceConfig, GuidancePolicy, policy_factory
from skillsim.session import PolicyFailed, Session
from skillsim.trace import summary
from tests.conftest import MAX_FORCE_N, run_cli, session_config, strict_json


def push_up(observation):
    """A user's policy function: 0.5 N upward."""
    return np.array([0.0, 0.0, 0.5])


class PushDown(GuidancePolicy):
    """A user's policy class: 0.5 N downward."""

    def __init__(self, config):
        self.config = config

    def command(self, observation):
        return ForceCommand(np.array([0.0, 0.0, -0.5]))


@pytest.mark.parametrize("name", sorted(GUIDANCE))
def test_every_policy_runs_within_the_device_limits_and_repeats(name):
    config = session_config(hand="left", seed=1, duration=3.0, guidance=name)
    a, b = Session(config).run(), Session(config).run()
    np.testing.assert_array_equal(a.measured, b.measured)
    assert a.peak_force_n <= MAX_FORCE_N + 1e-9
    # each one acts, but `paper` only from its first full 20 s window on
    assert (np.abs(a.device_force).max() > 0) == (name not in ("none", "paper"))


def paired(policy: str, seeds=(2, 3), duration=30.0, **guidance) -> list[tuple[dict, dict]]:
    out = []
    for seed in seeds:
        base = summary(Session(session_config(hand="left", seed=seed, duration=duration)).run())
        config = session_config(
            hand="left", seed=seed, duration=duration, guidance=policy,
            guidance_config=GuidanceConfig(**guidance),
        )  # fmt: skip
        out.append((base, summary(Session(config).run())))
    return out


def test_canceller_reduces_tremor():
    for base, guided in paired("canceller"):
        assert guided["tremor_energy"] < 0.95 * base["tremor_energy"]


def test_fixture_pulls_toward_the_path():
    for base, guided in paired("fixture"):
        assert guided["path_rmse_mm"] < 0.85 * base["path_rmse_mm"]


def test_random_guidance_is_not_free():
    for base, guided in paired("random", duration=10.0):
        assert guided["tracking_rmse_mm"] > 1.5 * base["tracking_rmse_mm"]


def test_bandpass_passes_its_band_only():
    dt = 1 / 990
    b0, b1, b2, a1, a2 = bandpass_coefficients(6.0, 12.0, dt)

    def gain(f):
        z = np.exp(-1j * 2 * np.pi * f * dt)
        return abs((b0 + b1 * z + b2 * z**2) / (1 + a1 * z + a2 * z**2))

    assert gain(np.sqrt(72.0)) == pytest.approx(1.0, abs=1e-6)
    assert gain(6.0) == pytest.approx(gain(12.0), rel=1e-3) and 0.6 < gain(6.0) < 0.8
    assert gain(1.0) < 0.2


def test_user_policies_load_from_module_attr():
    for name, sign in (("tests.test_policies:push_up", 1), ("tests.test_policies:PushDown", -1)):
        config = session_config(duration=2.0, guidance=name)
        trace = Session(config).run()
        assert np.sign(trace.device_force[:, 2].mean()) == sign
    with pytest.raises(ConfigError, match="cannot load"):
        policy_factory("tests.no_such_module:thing")
    with pytest.raises(ConfigError, match="expected one of"):
        policy_factory("nonsense")
    with pytest.raises(ConfigError, match="policy file not found"):
        policy_factory("missing.zip")


def test_compare_writes_paired_results(tmp_path, capsys):
    out = tmp_path / "cmp"
    code, printed, _ = run_cli(
        ["compare", "--policies", "none,fixture", "--hands", "left", "--seeds", "2",
         "--duration", "21", "--workers", "1", "--out", str(out)],
        capsys,
    )  # fmt: skip
    assert code == 0 and "path RMSE" in printed
    written = {"results.csv", "summary.md", "compare.png", "journal.jsonl"}
    assert {p.name for p in out.iterdir()} == written
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert [(r["policy"], r["seed"]) for r in rows] == [
        ("none", "0"), ("none", "1"), ("fixture", "0"), ("fixture", "1")
    ]  # fmt: skip
    for seed in ("0", "1"):  # paired: the fixture lowers the path error on the same seed
        none, fixture = (next(r for r in rows if r["seed"] == seed and r["policy"] == p)
                         for p in ("none", "fixture"))  # fmt: skip
        assert float(fixture["path_rmse_mm"]) < float(none["path_rmse_mm"])
        assert 0 <= float(fixture["expert_prob"]) <= 1
    assert "| fixture | left | 2 | 0 |" in (out / "summary.md").read_text()


def test_a_policy_that_kills_its_worker_fails_its_runs_and_not_the_sweep(
    tmp_path, capsys, monkeypatch
):
    (tmp_path / "killer.py").write_text(
        "import os\n\ndef policy(observation):\n    os._exit(3)  # the worker dies\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))  # the forked workers import it too
    out = tmp_path / "cmp"
    code, _, err = run_cli(
        [
            "compare",
            "--policies",
            "none,killer:policy",
            "--hands",
            "left",
            "--seeds",
            "8",
            "--duration",
            "3",
            "--workers",
            "2",
            "--out",
            str(out),
        ],
        capsys,
    )  # fmt: skip  (two jobs: a batch of 8 runs per policy)
    assert code == 0, err
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert [r["status"] for r in rows] == ["done"] * 8 + ["failed"] * 8
    assert all("worker process died" in r["error"] for r in rows[8:])
    assert all(r["error"] == "" and float(r["tracking_rmse_mm"]) > 0 for r in rows[:8])
    assert "**Failed**: 8 runs failed twice" in (out / "summary.md").read_text()
    assert "skillsim: 8 runs failed twice and have no figures; the first: killer:policy" in err


def test_compare_rejects_unknown_policies_before_running(capsys):
    code, _, err = run_cli(["compare", "--policies", "none,bogus", "--seeds", "1"], capsys)
    assert code == 2 and "bogus" in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_a_trained_ppo_agent_runs_through_compare(tmp_path, capsys):
    sb3 = pytest.importorskip("stable_baselines3")
    import gymnasium as gym

    env = gym.make("skillsim/Guidance-v0", hand="left", duration_s=5.0)
    model = sb3.PPO("MlpPolicy", env, n_steps=256, batch_size=64, seed=0, verbose=0)
    model.learn(total_timesteps=512)  # two updates: what it learns does not matter here
    path = tmp_path / "agent.zip"
    model.save(path)
    out = tmp_path / "cmp"
    code, _, _ = run_cli(
        ["compare", "--policies", f"none,{path}", "--hands", "left", "--seeds", "1",
         "--duration", "5", "--workers", "1", "--out", str(out)],
        capsys,
    )  # fmt: skip
    assert code == 0
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert rows[1]["policy"] == str(path) and rows[1]["status"] == "done"
    # the agent's row is the run `skillsim run --guidance agent.zip` gives for the same seed
    alone = tmp_path / "alone.json"
    run = ["run", "--hand", "left", "--seed", "0", "--duration", "5", "--guidance", str(path),
           "--json", str(alone)]  # fmt: skip
    assert run_cli(run, capsys)[0] == 0
    figures = strict_json(alone)
    for measure in ("tracking_rmse_mm", "tremor_energy", "mean_force_n"):
        assert float(rows[1][measure]) == pytest.approx(figures[measure], rel=1e-9)


def test_an_agent_of_normalised_actions_acts_as_in_its_env(tmp_path):
    """A model trained with ``normalize_actions=True`` acts in [-1, 1]: inside ``skillsim run``
    its action stands for the same force as in the env it learned in."""
    sb3 = pytest.importorskip("stable_baselines3")
    import gymnasium as gym

    from skillsim.envs.learned import policy_file

    env = gym.make("skillsim/Guidance-v0", duration_s=2.0, normalize_actions=True)
    path = tmp_path / "unit.zip"
    sb3.PPO("MlpPolicy", env, n_steps=64, batch_size=64, seed=0).save(path)
    trace = Session(session_config(hand="left", duration=2.0, guidance=str(path))).run()
    model = policy_file(str(path))(None).model
    observation, _ = env.reset(seed=0)
    for _ in trace.time:  # the env, fed the agent's own actions, gives the same run
        action, _ = model.predict(observation, deterministic=True)
        observation, *_ = env.step(action)
    in_env = env.unwrapped.trace()
    assert np.abs(trace.device_force).max() > 0  # the agent acts (a little: untrained)
    np.testing.assert_allclose(in_env.device_force, trace.device_force, rtol=1e-9, atol=1e-12)


def returns_text(observation):
    return "up"


class NoConfig(GuidancePolicy):
    def __init__(self):
        pass


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("tests.test_policies:NoConfig", "must take the GuidanceConfig"),
        (":nothing", "cannot load"),
    ],
)
def test_broken_user_policies_are_one_line_errors(name, message):
    with pytest.raises(ConfigError, match=message):
        Session(session_config(duration=1.0, guidance=name)).run()


def test_a_user_policy_returning_no_force_stops_the_run_like_a_divergence():
    with pytest.raises(PolicyFailed, match="returned 'up', not 3 forces") as caught:
        Session(session_config(duration=1.0, guidance="tests.test_policies:returns_text")).run()
    assert len(caught.value.trace.time) == 0


def test_a_session_runs_once():
    session = Session(session_config(duration=1.0))
    session.run()
    with pytest.raises(RuntimeError, match="runs once"):
        session.run()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--hands", ""], "at least one hand"),
        (["--policies", "none,none"], "names one twice"),
    ],
)
def test_compare_rejects_empty_or_repeated_names(capsys, args, message):
    code, _, err = run_cli(["compare", "--seeds", "1", *args], capsys)
    assert code == 2 and message in err


def test_compare_in_batches_gives_the_rows_of_runs_alone():
    from skillsim import compare

    config = compare.CompareConfig(
        policies=("none", "skill", "damping"), seeds=2, duration_s=3.0, batch=4
    )
    rows = compare.run(config, Backend(workers=1))
    alone = [
        compare.trial(policy, config.guidance, "squiggly", "left", seed, 3.0)
        for policy in config.policies
        for seed in range(2)
    ]
    assert rows == alone


@pytest.mark.parametrize(
    ("duration", "shown"), [(None, "trials of 60 s"), (12.5, "trials of 12.5 s")]
)
def test_the_comparison_figure_says_what_ran(duration, shown):
    from skillsim import compare

    config = compare.CompareConfig(policies=("none", "skill"), seeds=3, duration_s=duration)
    title = compare._figure_title(config)  # the scenario's own length when none is given
    assert shown in title and "squiggly" in title and "seeds 0–2" in title
