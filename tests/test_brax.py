"""mjx_push's names in Brax's registry (mjx_push.brax_env) and Brax's own SAC trainer on them."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax import envs
from brax.envs.wrappers import training as brax_wrappers
from brax.training.agents.sac import networks as sac_networks
from brax.training.agents.sac import train as sac

import mjx_push.brax_env  # noqa: F401  (registers the names)
from mjx_push.brax_env import BRAX_NAMES, BraxPushEnv

POINT = dict(distance_threshold=0.1, episode_length=20, action_scale=0.15)


def _tiny_sac(env, episode_length: int, num_timesteps: int):
    """A few hundred env steps of Brax SAC with [16, 16] networks; returns (metrics per evaluation, params)."""
    seen = []
    make_inference, params, metrics = sac.train(
        environment=env,
        num_timesteps=num_timesteps,
        episode_length=episode_length,
        num_envs=4,
        num_eval_envs=4,
        batch_size=16,
        min_replay_size=64,
        max_replay_size=1024,
        num_evals=2,
        grad_updates_per_step=1,
        network_factory=functools.partial(sac_networks.make_sac_networks, hidden_layer_sizes=(16, 16)),
        progress_fn=lambda step, m: seen.append((step, dict(m))),
        seed=0,
    )
    return seen, params


def test_device_put_replicated_is_back_for_brax_trainers():
    x = {"a": jnp.arange(3.0), "b": jnp.zeros((2, 2))}
    out = jax.device_put_replicated(x, jax.local_devices())
    n = len(jax.local_devices())
    assert out["a"].shape == (n, 3) and out["b"].shape == (n, 2, 2)
    np.testing.assert_array_equal(out["a"][0], x["a"])


def test_every_task_is_registered_with_its_settings():
    assert set(BRAX_NAMES) <= set(envs._envs)
    push = envs.get_environment("mjx_push_franka_push")
    assert isinstance(push, BraxPushEnv) and push.task_env.cfg.task == "push"
    assert (push.observation_size, push.action_size) == (21, 3)
    pnp = envs.get_environment("mjx_push_franka_pick_and_place", reward_type="dense")
    assert pnp.task_env.cfg.reward_type == "dense" and (pnp.observation_size, pnp.action_size) == (22, 4)
    with pytest.raises(ValueError, match="did you mean 'reward_type'"):
        envs.get_environment("mjx_push_franka_push", reward_typ="dense")
    # the push state's info carries both goals (traced, not compiled)
    shapes = jax.eval_shape(push.reset, jax.random.PRNGKey(0))
    assert shapes.info["achieved_goal"].shape == shapes.info["desired_goal"].shape == (3,)
    assert shapes.obs.shape == (21,)


def test_info_keeps_the_goals_of_the_state_the_step_reached():
    env = brax_wrappers.wrap(envs.get_environment("mjx_push_point", **POINT), episode_length=POINT["episode_length"])
    reset, step = jax.jit(env.reset), jax.jit(env.step)
    state = reset(jax.random.split(jax.random.PRNGKey(0), 8))
    np.testing.assert_array_equal(state.info["desired_goal"], state.obs[:, -2:])
    ended = np.zeros(8, bool)
    for _ in range(POINT["episode_length"]):
        prev = state
        state = step(state, jnp.ones((8, 2)) * 0.5)
        reached = state.pipeline_state.obs  # where every slot is after the step (first state where done)
        done = np.asarray(state.done, bool)
        live = ~done
        np.testing.assert_array_equal(state.info["achieved_goal"][live], reached["achieved_goal"][live])
        np.testing.assert_array_equal(state.info["desired_goal"], prev.obs[:, -2:])  # the goal that was chased
        if done.any():  # the observation restarted; info still shows where the finished episode ended
            np.testing.assert_array_equal(state.obs[done], state.info["first_obs"][done])
            dist = np.linalg.norm(state.info["achieved_goal"][done] - state.info["desired_goal"][done], axis=-1)
            succeeded = np.asarray(state.info["is_success"], bool)[done]
            np.testing.assert_array_equal(dist <= POINT["distance_threshold"], succeeded)
        ended |= done
    assert ended.all()  # the time limit ended every slot's episode at the latest


@pytest.mark.slow
def test_brax_sac_trains_on_the_point_task():
    seen, params = _tiny_sac(envs.get_environment("mjx_push_point", **POINT), POINT["episode_length"], 512)
    assert [s for s, _ in seen][-1] >= 512 and len(seen) == 2
    assert all(np.isfinite(v) for _, m in seen for v in jax.tree.leaves(m))
    assert np.all(np.isfinite(np.concatenate([np.ravel(x) for x in jax.tree.leaves(params)])))


@pytest.mark.slow
def test_brax_sac_trains_on_franka_push():
    seen, params = _tiny_sac(envs.get_environment("mjx_push_franka_push"), 50, 512)
    assert [s for s, _ in seen][-1] >= 512
    assert "eval/episode_reward" in seen[-1][1] and np.isfinite(seen[-1][1]["eval/episode_reward"])
    assert np.all(np.isfinite(np.concatenate([np.ravel(x) for x in jax.tree.leaves(params)])))
