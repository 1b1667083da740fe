"""The Gymnasium VectorEnv adapter (mjx_push.gym_env) driven by a random policy on the CPU."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.vector import AutoresetMode  # noqa: E402

from mjx_push.gym_env import MJXVectorEnv  # noqa: E402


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
