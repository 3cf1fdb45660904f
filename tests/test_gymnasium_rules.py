"""Gymnasium's own generic tests of an env and of vector envs, ported onto skillsim's envs:
determinism with ``data_equivalence``, pickling, the spec's JSON round trip, the wrappers
that read the spec, copies out of step in every vector mode and autoreset mode,
``reset_mask``, seeds, rendering (and ``RecordVideo``), normalised actions; then
Stable-Baselines3's ``check_env`` and short SAC and PPO runs through our vector env."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils.env_checker import check_env, data_equivalence
from gymnasium.vector import AutoresetMode

import skillsim  # noqa: F401  (registers the envs)
from skillsim.course import CourseConfig
from skillsim.envs.guidance_vector import GuidanceVectorEnv
from skillsim.policy import GuidanceConfig
from tests.conftest import MAX_FORCE_N

GUIDANCE = "skillsim/Guidance-v0"
#: the env's variants, each short: an episode ends (and the next begins) within a test
VARIANTS = {
    "force": {"duration_s": 1.0},
    "skill": {"duration_s": 2.5, "policy": "skill"},  # guided from 2 s on
    "impedance": {"duration_s": 1.0, "action_mode": "impedance"},
    "normalized": {"duration_s": 1.0, "normalize_actions": True},
}
#: SyncVectorEnv's three autoreset modes
MODES = [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED]


def small_actions(space: gym.spaces.Box, rng: np.random.Generator) -> np.ndarray:
    """Random actions of a (batched) Box, a tenth of its range (large forces diverge)."""
    middle, half = (space.high + space.low) / 2, (space.high - space.low) / 2
    return (middle + 0.1 * half * rng.uniform(-1, 1, space.shape)).astype(space.dtype)


@pytest.mark.parametrize("kwargs", VARIANTS.values(), ids=VARIANTS)
def test_env_determinism_rollout(kwargs):
    """Gymnasium's ``test_env_determinism_rollout``: two envs, one seed, the same actions:
    observations, rewards, ends and infos equal (``data_equivalence``, exact), over an
    episode's end and the next reset."""
    env_1 = gym.make(GUIDANCE, disable_env_checker=True, **kwargs)
    env_2 = gym.make(GUIDANCE, disable_env_checker=True, **kwargs)
    assert data_equivalence(env_1.reset(seed=0), env_2.reset(seed=0), exact=True)
    env_1.action_space.seed(0)
    ends = 0
    for step in range(round(kwargs["duration_s"] * 30) + 10):
        action = env_1.action_space.sample() * 0.05  # a sample of the space, small
        one, two = env_1.step(action), env_2.step(action)
        assert data_equivalence(one, two, exact=True), step
        assert env_1.observation_space.contains(one[0])
        if one[2] or one[3]:
            ends += 1
            assert "summary" in one[4] and None not in one[4]["summary"].values()
            assert data_equivalence(env_1.reset(seed=0), env_2.reset(seed=0), exact=True)
    assert ends == 1


def test_pickle_env_and_a_pickled_episode_goes_on_as_the_original():
    """Gymnasium's ``test_pickle_env``; then an env pickled mid-episode (the skill policy
    guiding it) steps on exactly as the original does."""
    env = gym.make(GUIDANCE, policy="skill", duration_s=3.0)
    action = env.action_space.sample() * 0.05
    env_reset, env_step = env.reset(seed=123), env.step(action)
    twin = pickle.loads(pickle.dumps(env))
    assert data_equivalence(env_reset, twin.reset(seed=123))
    assert data_equivalence(env_step, twin.step(action))
    for _ in range(70):  # into the guided part
        env.step(action)
        twin.step(action)
    later = pickle.loads(pickle.dumps(env))
    for _ in range(5):
        assert data_equivalence(env.step(action), later.step(action), exact=True)
    assert env.unwrapped.trace().novice_prob[-1] == later.unwrapped.trace().novice_prob[-1]


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        (GUIDANCE, {"guidance_config": GuidanceConfig(damping_ns_m=20.0), "policy": "skill"}),
        (GUIDANCE, {"guidance_config": {"damping_ns_m": 20.0}, "hand_overrides": {}}),
        ("skillsim/Course-v0", {"config": CourseConfig(sessions=1, trials=1)}),
    ],
    ids=["config object", "config dict", "course config"],
)
def test_spec_to_json_and_back_makes_the_same_env(env_id, kwargs):
    """Gymnasium's ``test_env_spec_to_from_json`` and the spec stack's re-make: a config
    object becomes its fields in the JSON, and ``gym.make`` takes them back."""
    env = gym.make(env_id, **kwargs)
    recreated_spec = EnvSpec.from_json(env.spec.to_json())
    if all(not hasattr(v, "__dataclass_fields__") for v in kwargs.values()):
        assert recreated_spec == env.spec
    twin = gym.make(recreated_spec)
    assert twin.unwrapped.config == env.unwrapped.config
    assert data_equivalence(twin.reset(seed=2), env.reset(seed=2), exact=True)


def test_the_registration_has_max_episode_steps_for_the_wrappers_that_read_it():
    assert gym.spec(GUIDANCE).max_episode_steps == 1800  # 60 s, the default episode
    env = gym.wrappers.TimeAwareObservation(gym.make(GUIDANCE, duration_s=1.0))
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(np.zeros(3, np.float32))
    assert obs.shape == (40,) and obs[-1] == 1
    limited = gym.make(GUIDANCE, duration_s=2.0, max_episode_steps=10)
    limited.reset(seed=0)
    ends = [limited.step(np.zeros(3, np.float32))[3] for _ in range(10)]
    assert ends == [False] * 9 + [True]


def out_of_step_rollout(envs: gym.vector.VectorEnv, steps: int, seed: int = 4) -> list:
    """Everything a vector env returns over ``steps`` steps in which copy 0 diverges at once
    (the full force upward) and the others run on: episodes of different lengths. In the
    Disabled autoreset mode an ended copy is reset with ``reset_mask``."""
    rng = np.random.default_rng(seed)
    returned = [envs.reset(seed=seed)]
    push = np.zeros(envs.action_space.shape, np.float32)
    push[0, 2] = MAX_FORCE_N
    for _ in range(steps):
        actions = small_actions(envs.action_space, rng)
        actions[0] = push[0]
        returned.append(envs.step(actions))
        if envs.metadata["autoreset_mode"] == AutoresetMode.DISABLED:
            ended = returned[-1][2] | returned[-1][3]
            if ended.any():
                returned.append(envs.reset(options={"reset_mask": ended}))
    return returned


@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.value)
def test_copies_out_of_step_in_every_vector_mode_give_what_sync_gives(mode):
    """A copy that diverges within 0.1 s beside copies that run their whole episode: our vector
    env, Gymnasium's SyncVectorEnv and AsyncVectorEnv give the same arrays and infos
    (``data_equivalence``, exact), in each autoreset mode, with the registration's
    ``max_episode_steps``."""
    kwargs = {"hand": "left", "duration_s": 1.0}
    ours = gym.make_vec(
        GUIDANCE, 3, vectorization_mode="vector_entry_point", autoreset_mode=mode, **kwargs
    )
    sync = gym.make_vec(
        GUIDANCE, 3, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}, **kwargs
    )
    assert isinstance(ours, GuidanceVectorEnv) and ours.metadata["autoreset_mode"] == mode
    mine, theirs = out_of_step_rollout(ours, 40), out_of_step_rollout(sync, 40)
    assert len(mine) == len(theirs)
    for step, (a, b) in enumerate(zip(mine, theirs, strict=True)):
        assert data_equivalence(a, b, exact=True), step
    if mode == AutoresetMode.NEXT_STEP:  # async once: it is slow to start
        asynchronous = gym.make_vec(GUIDANCE, 3, vectorization_mode="async", **kwargs)
        again = out_of_step_rollout(asynchronous, 40)
        for step, (a, b) in enumerate(zip(again, theirs, strict=True)):
            assert data_equivalence(a, b, exact=True), step
        asynchronous.close()


def test_the_vector_env_steps_a_skill_episode_as_a_sync_vector_env_does():
    """The batched transfers and servo, with a copy out of step: as SyncVectorEnv, bit for bit."""
    kwargs = {"hand": "left", **VARIANTS["skill"]}
    ours = gym.make_vec(GUIDANCE, 3, vectorization_mode="vector_entry_point", **kwargs)
    sync = gym.make_vec(GUIDANCE, 3, vectorization_mode="sync", **kwargs)
    for step, (a, b) in enumerate(
        zip(out_of_step_rollout(ours, 80), out_of_step_rollout(sync, 80), strict=True)
    ):
        assert data_equivalence(a, b, exact=True), step


def test_reset_mask_and_seeds_as_sync_vector_env_does_them():
    kwargs = {"duration_s": 1.0}
    ours = gym.make_vec(GUIDANCE, 3, vectorization_mode="vector_entry_point", **kwargs)
    sync = gym.make_vec(GUIDANCE, 3, vectorization_mode="sync", **kwargs)
    for envs in (ours, sync):
        envs.reset(seed=[7, 8, 9])
        assert envs.np_random_seed == (7, 8, 9)
    rng = np.random.default_rng(0)
    mask = np.array([False, True, False])
    for step in range(12):
        actions = small_actions(ours.action_space, rng)
        assert data_equivalence(ours.step(actions), sync.step(actions), exact=True)
        if step == 5:  # copy 1 starts again, the others go on
            mine = ours.reset(seed=[None, 3, None], options={"reset_mask": mask})
            assert data_equivalence(
                mine, sync.reset(seed=[None, 3, None], options={"reset_mask": mask}), exact=True
            )
            assert set(mine[1]["_index"].nonzero()[0]) == {1}
            assert ours.np_random_seed == (7, 3, 9)
    for bad, error in [([True, False, True], TypeError), (np.zeros(3, bool), ValueError)]:
        with pytest.raises(error, match="reset_mask"):
            ours.reset(options={"reset_mask": bad})


def is_a_picture(frame: np.ndarray) -> bool:
    """A frame with the arm on a background: many colours, neither blank nor uniform."""
    colours = np.unique(frame.reshape(-1, 3), axis=0)
    return frame.dtype == np.uint8 and len(colours) > 100 and frame.std() > 5


def test_render_rgb_array_draws_the_arm_and_the_target(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "egl")
    env = gym.make(GUIDANCE, duration_s=1.0, render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (120, 160, 3) and is_a_picture(first)
    r, g, b = (first[..., k].astype(int) for k in range(3))
    assert ((g > 150) & (r < 100)).sum() > 5  # the path, green
    assert ((r > 60) & (r > 2 * g) & (r > 2 * b)).sum() > 5  # the target, red (not orange)
    for _ in range(15):
        env.step(np.array([0.0, 0.0, 2.0], np.float32))
    assert not np.array_equal(env.render(), first)  # the arm moved
    twin = pickle.loads(pickle.dumps(env))  # the renderer is made anew
    assert is_a_picture(twin.render())
    env.close()
    frames = gym.make_vec(
        GUIDANCE,
        2,
        vectorization_mode="vector_entry_point",
        render_mode="rgb_array",
        duration_s=1.0,
        width=64,
        height=64,
    )
    frames.reset(seed=0)
    assert [f.shape for f in frames.render()] == [(64, 64, 3)] * 2
    frames.close()


def test_record_video_writes_an_episode(tmp_path, monkeypatch):
    pytest.importorskip("moviepy")
    monkeypatch.setenv("MUJOCO_GL", "egl")
    env = gym.wrappers.RecordVideo(
        gym.make(GUIDANCE, duration_s=1.0, render_mode="rgb_array", width=96, height=96),
        str(tmp_path / "videos"),
        episode_trigger=lambda episode: True,
        disable_logger=True,
    )
    env.reset(seed=0)
    while not any(env.step(np.zeros(3, np.float32))[2:4]):
        pass
    env.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    assert video.stat().st_size > 1000


def test_normalized_actions_stand_for_the_devices_range():
    raw = gym.make(GUIDANCE, duration_s=1.0)
    unit = gym.make(GUIDANCE, duration_s=1.0, normalize_actions=True)
    assert unit.action_space == gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
    raw.reset(seed=1)
    unit.reset(seed=1)
    force = np.array([0.0, 0.53125, -0.53125], np.float32)  # +-1/16 of the unit box: exact
    for _ in range(5):
        a = raw.step(force)
        b = unit.step(np.array([0.0, 0.0625, -0.0625], np.float32))
        assert data_equivalence(a, b, exact=True)
    imp = gym.make(GUIDANCE, duration_s=1.0, action_mode="impedance", normalize_actions=True)
    assert imp.action_space.shape == (9,) and imp.action_space.high.max() == 1.0
    check_env(unit.unwrapped, skip_render_check=True)


def test_stable_baselines3_check_env_passes():
    env_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env_checker.check_env(gym.make(GUIDANCE, duration_s=1.0, normalize_actions=True))


@pytest.mark.parametrize("algorithm", ["SAC", "PPO"])
def test_sac_and_ppo_learn_through_our_vector_env(algorithm):
    """SB3's random warm-up (SAC) and rollouts (PPO) through GuidanceVectorEnv, whose copies
    end at different steps (one diverges at once in each episode)."""
    sb3 = pytest.importorskip("stable_baselines3")
    from skillsim.envs.sb3 import SB3VecEnv

    envs = gym.make_vec(
        GUIDANCE,
        2,
        vectorization_mode="vector_entry_point",
        autoreset_mode="SameStep",
        duration_s=1.0,
        normalize_actions=True,
    )
    venv = SB3VecEnv(envs)
    if algorithm == "SAC":
        model = sb3.SAC("MlpPolicy", venv, learning_starts=40, batch_size=32, seed=0)
    else:
        model = sb3.PPO("MlpPolicy", venv, n_steps=48, batch_size=48, n_epochs=1, seed=0)
    model.learn(total_timesteps=96)
    assert model.num_timesteps >= 96
    venv.seed(5)
    observations = venv.reset()
    assert observations.shape == (2, 39)
    ended: dict[int, list[dict]] = {0: [], 1: []}
    for _ in range(70):  # copy 0 is pushed off its path in its first episode only
        actions = np.zeros((2, 3), np.float32)
        if not ended[0]:
            actions[0] = 1.0  # the full force on every axis
        _, rewards, dones, infos = venv.step(actions)
        assert rewards.dtype == np.float32
        for k in np.flatnonzero(dones):
            ended[k].append(infos[k])
    diverged, *_ = ended[0]
    assert "diverged" in diverged and not diverged["TimeLimit.truncated"]
    assert all(info["TimeLimit.truncated"] for info in ended[1])  # ran out of time
    assert all(info["terminal_observation"].shape == (39,) for info in ended[0] + ended[1])


def test_course_env_checks_its_actions_ends_clearly_and_pickles():
    """Course-v0: an action is finite and of shape (1,) (else a ValueError that says so);
    after the last trial a step is a RuntimeError until reset; its config may be a dict;
    pickled between trials it goes on as the original."""
    env = gym.make("skillsim/Course-v0", config={"sessions": 1, "trials": 2})
    assert env.unwrapped.config == CourseConfig(sessions=1, trials=2)
    env.reset(seed=0)
    for bad in ([np.nan], [np.inf], [], [0.5, 0.5], [[0.5]], 0.5):
        with pytest.raises(ValueError, match=r"action: expected \(1,\) finite"):
            env.unwrapped.step(np.array(bad, dtype=float))
    twin = pickle.loads(pickle.dumps(env))
    first, mirrored = env.step(np.array([2.0], np.float32)), twin.step(np.array([2.0]))
    assert first[4]["row"]["gain"] == 1.0  # clipped to [0, 1]
    assert data_equivalence(first, mirrored, exact=True)
    *_, terminated, _, info = env.step(np.array([0.3], np.float32))
    assert terminated and [row["block"] for row in info["tests"]] == [
        "post",
        "retention",
        "transfer",
    ]
    with pytest.raises(RuntimeError, match="the course has ended: call reset"):
        env.unwrapped.step(np.array([0.3], np.float32))
    with pytest.raises(ValueError, match="config"):
        gym.make("skillsim/Course-v0", config={"trials": 0})
