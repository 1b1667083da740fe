"""The Gymnasium VectorEnv adapter (mjx_push.interop.gym_env) driven by a random policy on the CPU."""

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from conftest import Compiled
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

from mjx_push.interop.gym_env import MJXGoalEnv, MJXVectorEnv
from mjx_push.interop.registration import ENV_IDS


@pytest.fixture(scope="module")
def gym_vec(push_vec):
    envs = MJXVectorEnv(compiled=push_vec)  # reuses the session's jitted VecEnv reset/step
    yield envs
    envs.close()


def test_spaces_and_metadata(gym_vec):
    n = gym_vec.num_envs
    assert gym_vec.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert isinstance(gym_vec.single_observation_space, gym.spaces.Dict)
    assert set(gym_vec.single_observation_space.spaces) == {"observation", "achieved_goal", "desired_goal"}
    assert gym_vec.single_observation_space["observation"].shape == (18,)
    assert gym_vec.single_observation_space["desired_goal"].shape == (3,)
    assert gym_vec.single_action_space.shape == (3,)
    assert gym_vec.action_space.shape == (n, 3)
    assert gym_vec.observation_space["observation"].shape == (n, 18)


def test_random_policy_episodes(gym_vec):
    n = gym_vec.num_envs
    obs, info = gym_vec.reset(seed=0)
    assert gym_vec.observation_space.contains(obs)
    obs2, _ = gym_vec.reset(seed=0)
    np.testing.assert_array_equal(obs["desired_goal"], obs2["desired_goal"])  # seeded reset repeats
    gym_vec.action_space.seed(0)
    ends = np.zeros(n, int)
    t_len = gym_vec.env.episode_length
    for t in range(2 * t_len + 1):
        actions = gym_vec.action_space.sample()
        prev = obs
        obs, rew, term, trunc, info = gym_vec.step(actions)
        assert gym_vec.observation_space.contains(obs)
        assert rew.shape == term.shape == trunc.shape == (n,)
        assert rew.dtype == np.float32 and term.dtype == bool and trunc.dtype == bool
        assert not np.any(term & trunc)
        final = info["final_obs"]
        assert gym_vec.observation_space.contains(final)
        done = term | trunc
        np.testing.assert_array_equal(info["_final_obs"], done)
        # The reward describes the step taken: it is compute_reward at the pre-reset observation.
        np.testing.assert_array_equal(rew, gym_vec.compute_reward(final["achieved_goal"], final["desired_goal"], info))
        np.testing.assert_array_equal(info["is_success"], rew == 0.0)
        # Not-done slots: final_obs is obs; done slots restart (same-step autoreset).
        np.testing.assert_array_equal(final["observation"][~done], obs["observation"][~done])
        np.testing.assert_array_equal(final["desired_goal"], prev["desired_goal"])
        if done.any():
            assert not np.array_equal(obs["desired_goal"][done], prev["desired_goal"][done])
        ends += done
    assert ends.min() >= 2  # every slot finished two episodes (time limit at the latest)


def test_compute_reward_broadcasts(gym_vec):
    ag = np.zeros((5, 3), np.float32)
    dg = np.zeros((5, 3), np.float32)
    dg[:2, 0] = 0.2
    np.testing.assert_array_equal(gym_vec.compute_reward(ag, dg, {}), [-1, -1, 0, 0, 0])
    assert gym_vec.compute_reward(ag[0], dg[0], {}).shape == ()


def test_bad_actions_rejected(gym_vec):
    gym_vec.reset(seed=1)
    with pytest.raises(ValueError, match="num_envs, action_size"):
        gym_vec.step(np.zeros((gym_vec.num_envs + 1, 3)))


# ----------------------------------------------------------------------------- registered ids

PUSH_ID = "mjx_push/FrankaPushSparse-v0"


@pytest.fixture()
def push_single(push_env, push_reset, push_step):
    """``gymnasium.make(PUSH_ID)`` on the session's jitted single-env reset/step."""
    env = gym.make(PUSH_ID, compiled=Compiled(push_env, push_reset, push_step))
    yield env
    env.close()


def test_import_registers_the_report_ids_without_jax():
    r = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys, mjx_push, gymnasium as g; "
            "print(sorted(k for k in g.registry if k.startswith('mjx_push/'))); print('jax' in sys.modules)",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    ids, jax_loaded = r.stdout.splitlines()
    assert (
        eval(ids)
        == sorted(ENV_IDS)
        == sorted(f"mjx_push/Franka{t}{w}-v0" for t in ("Push", "Slide", "PickAndPlace") for w in ("Sparse", "Dense"))
    )
    assert jax_loaded == "False"
    for i in ENV_IDS:
        spec = gym.spec(i)
        assert spec.max_episode_steps == 50
        assert spec.kwargs["reward_type"] == ("dense" if "Dense" in i else "sparse")
    assert gym.spec("mjx_push/FrankaPickAndPlaceDense-v0").kwargs["task"] == "pick_and_place"


def test_made_env_is_a_goal_env_with_a_50_step_time_limit(push_single):
    env = push_single
    assert isinstance(env.unwrapped, MJXGoalEnv) and env.spec.max_episode_steps == 50
    assert set(env.observation_space.spaces) == {"observation", "achieved_goal", "desired_goal"}
    obs, info = env.reset(seed=3)
    env.action_space.seed(3)
    for t in range(1, 51):
        obs, rew, term, trunc, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        ag, dg = obs["achieved_goal"], obs["desired_goal"]
        assert rew == env.unwrapped.compute_reward(ag, dg, info) and isinstance(rew, float)
        assert term == (bool(env.unwrapped.compute_terminated(ag, dg, info)) or info["nonfinite"])
        assert not env.unwrapped.compute_truncated(ag, dg, info)
        assert info["is_success"] == (rew == 0.0)
        if term:
            break
        assert trunc == (t == 50)  # the TimeLimit's truncation, at step 50
    assert term or (t == 50 and trunc)
    batch = env.unwrapped.compute_reward(np.zeros((4, 3)), np.full((4, 3), [0.0, 0.0, 0.1]), {})
    assert batch.shape == (4,) and np.all(batch == -1.0)


def test_check_env_passes(push_single):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(push_single.unwrapped, skip_render_check=True)
    # Gymnasium only remarks that the (unbounded) observation boxes are unbounded, as for the report env.
    assert all("infinity" in str(w.message) for w in caught), [str(w.message) for w in caught]


def test_seeded_reset_repeats_and_unseeded_resets_differ(push_single):
    a, _ = push_single.reset(seed=7)
    b, _ = push_single.reset(seed=7)
    c, _ = push_single.reset()
    np.testing.assert_array_equal(a["desired_goal"], b["desired_goal"])
    assert not np.array_equal(a["desired_goal"], c["desired_goal"])


def test_make_vec_gives_the_batched_mjx_env(push_vec):
    envs = gym.make_vec(
        PUSH_ID, num_envs=push_vec.env.num_envs, vectorization_mode="vector_entry_point", compiled=push_vec
    )
    assert isinstance(envs, MJXVectorEnv) and envs.num_envs == push_vec.env.num_envs
    assert envs.cfg.episode_length == 50 and envs.spec.id == PUSH_ID
    obs, _ = envs.reset(seed=0)
    assert obs["observation"].shape == (envs.num_envs, 18)


def test_pick_and_place_id_has_the_gripper_action():
    env = gym.make("mjx_push/FrankaPickAndPlaceDense-v0")  # built, not compiled: nothing is stepped
    assert env.action_space.shape == (4,) and env.observation_space["observation"].shape == (19,)
    assert env.unwrapped.cfg.reward_type == "dense" and env.unwrapped.cfg.task == "pick_and_place"


@pytest.mark.parametrize(
    "make,error,message",
    [
        (lambda: gym.make("mjx_push/FrankaPushSprase-v0"), gym.error.NameNotFound, "FrankaPushSprase"),
        (lambda: gym.make(PUSH_ID, reward_typ="dense"), ValueError, "did you mean 'reward_type'"),
        (lambda: gym.make(PUSH_ID, dynamics="slow"), ValueError, "env.dynamics='slow' is not allowed"),
        (lambda: gym.make(PUSH_ID, episode_length=10), ValueError, "max_episode_steps"),
        (
            lambda: gym.make_vec(PUSH_ID, num_envs=0, vectorization_mode="vector_entry_point"),
            ValueError,
            "num_envs=0 is not allowed; it must be an integer >= 1",
        ),
        (
            lambda: gym.make_vec(PUSH_ID, num_envs=2.5, vectorization_mode="vector_entry_point"),
            ValueError,
            "num_envs=2.5 is not allowed",
        ),
    ],
)
def test_bad_ids_and_settings_are_refused_before_anything_is_built(make, error, message):
    with pytest.raises(error, match=message):
        make()


def test_single_env_renders_its_state(push_env, push_reset, push_step):
    import os

    from mjx_push import gl

    try:
        gl.ensure_backend()
    except gl.RenderBackendError as e:
        if os.environ.get("MJX_PUSH_REQUIRE_RENDER") == "1":
            raise
        pytest.skip(str(e))
    env = gym.make(PUSH_ID, render_mode="rgb_array", compiled=Compiled(push_env, push_reset, push_step))
    env.reset(seed=0)
    img = env.render()
    env.close()
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8 and img.std() > 10
    with pytest.raises(ValueError, match="render_mode='human' is not allowed"):
        MJXGoalEnv(task="point", render_mode="human")
    point = MJXGoalEnv(task="point", render_mode="rgb_array")  # the point task draws the plane from above
    point.reset(seed=0)
    img = point.render()
    assert img.shape == (240, 320, 3) and img.std() > 10


def test_compiled_programs_of_other_settings_are_refused(push_vec, push_env, push_reset, push_step):
    with pytest.raises(ValueError, match="asked for {'reward_type': 'dense'}"):
        gym.make_vec(
            "mjx_push/FrankaPushDense-v0",
            num_envs=push_vec.env.num_envs,
            vectorization_mode="vector_entry_point",
            compiled=push_vec,
        )
    with pytest.raises(ValueError, match="slots; asked for 2"):
        gym.make_vec(PUSH_ID, num_envs=2, vectorization_mode="vector_entry_point", compiled=push_vec)
    with pytest.raises(ValueError, match="asked for {'task': 'slide'}"):
        gym.make("mjx_push/FrankaSlideSparse-v0", compiled=Compiled(push_env, push_reset, push_step))
