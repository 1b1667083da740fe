"""Stable-Baselines3 / sb3-contrib on the registered env (``pip install -e '.[sb3]'``; skipped without it):
TQC + HerReplayBuffer through SB3's own wrappers of the single env, and through mjx_push.sb3's VecEnv."""

import gymnasium as gym
import numpy as np
import pytest
from conftest import Compiled

from mjx_push.interop.gym_env import MJXVectorEnv

TQC = pytest.importorskip("sb3_contrib").TQC
HerReplayBuffer = pytest.importorskip("stable_baselines3").HerReplayBuffer
sb3_check_env = pytest.importorskip("stable_baselines3.common.env_checker").check_env
SB3VecEnv = pytest.importorskip("mjx_push.sb3").SB3VecEnv  # imports stable_baselines3
pytestmark = pytest.mark.slow  # SB3 is not in the dev extra; with it, these take 1-4 min on the 2-core CPU

PUSH_ID = "mjx_push/FrankaPushSparse-v0"
TINY = dict(
    batch_size=64,
    buffer_size=2_000,
    learning_rate=1e-3,
    tau=0.05,
    gamma=0.95,
    device="cpu",
    seed=0,
    policy_kwargs=dict(net_arch=[32, 32], n_quantiles=5),
    top_quantiles_to_drop_per_net=1,
    replay_buffer_class=HerReplayBuffer,
    replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
)


@pytest.fixture()
def single(push_env, push_reset, push_step):
    env = gym.make(PUSH_ID, compiled=Compiled(push_env, push_reset, push_step))
    yield env
    env.close()


@pytest.fixture()
def vec(push_vec):
    venv = SB3VecEnv(MJXVectorEnv(compiled=push_vec))
    yield venv
    venv.close()


def _relabelled_rewards_are_the_envs(model, compute_reward):
    """Rewards of a replay sample (80 % relabelled by HER) equal the env's reward at their goals."""
    batch = model.replay_buffer.sample(256)
    achieved = batch.next_observations["achieved_goal"].numpy()
    desired = batch.observations["desired_goal"].numpy()
    np.testing.assert_array_equal(batch.rewards.numpy()[:, 0], compute_reward(achieved, desired, None))
    assert (batch.rewards.numpy() == 0).any()  # some relabelled goals are reached (the future strategy)


def test_sb3_env_checker_passes_on_the_single_env(single):
    sb3_check_env(single.unwrapped, warn=True)


def test_vec_adapter_reports_episode_ends_as_sb3_expects(vec):
    n = vec.num_envs
    obs = vec.reset()
    assert obs["observation"].shape == (n, 18)
    vec.action_space.seed(0)
    for t in range(1, 51):
        vec.step_async(np.stack([vec.action_space.sample() for _ in range(n)]))
        obs, rew, done, infos = vec.step_wait()
        assert rew.shape == done.shape == (n,) and len(infos) == n
        for i, info in enumerate(infos):
            assert ("terminal_observation" in info) == done[i]
            if done[i]:
                final = info["terminal_observation"]
                assert rew[i] == vec.env_method("compute_reward", final["achieved_goal"], final["desired_goal"], {})[0]
                assert info["TimeLimit.truncated"] == (not info["is_success"] and t == 50)
        if t == 50:
            assert done.all()  # the 50-step time limit at the latest
    assert vec.get_attr("num_envs") == [n] * n and vec.env_is_wrapped(object) == [False] * n


def test_tqc_her_learns_300_steps_on_the_single_env(single):
    model = TQC("MultiInputPolicy", single, learning_starts=100, **TINY)
    model.learn(300)
    assert model.num_timesteps == 300 and model.replay_buffer.size() == 300
    _relabelled_rewards_are_the_envs(model, single.unwrapped.compute_reward)


def test_tqc_her_learns_300_steps_on_the_vec_adapter(vec):
    n = vec.num_envs
    model = TQC("MultiInputPolicy", vec, learning_starts=51 * n, gradient_steps=n, **TINY)
    model.learn(300)
    assert model.num_timesteps == 300 and model.replay_buffer.size() == 300 // n
    _relabelled_rewards_are_the_envs(model, vec.venv.compute_reward)
    assert model._n_updates == n * sum(
        n * t > 51 * n for t in range(1, 300 // n + 1)
    )  # n per vector step after the start
