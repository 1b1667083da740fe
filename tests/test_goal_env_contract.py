"""The learners train any goal env with the contract (reset, step, sizes, compute_reward, is_success,
terminates_on_success), not only this package's: a 1-D reach written here, whose reward and success radius
exist nowhere else, is learned by SAC with HER through the one training loop."""

import jax
import jax.numpy as jnp
import numpy as np

from agents.algos import make_agent
from agents.config import build as build_config
from agents.replay import buffer as rb
from agents.replay import her
from agents.training.loop import make_train
from mjx_push.types import EnvState

RADIUS = 0.12  # the env's own success radius (the point env's settings know nothing of it)


class LineReach:
    """x in [-1, 1], x' = clip(x + 0.25 a); a goal on the line; reward 0 within RADIUS, else -2 (its own scale)."""

    observation_size = 1
    goal_size = 1
    action_size = 1
    episode_length = 12
    terminates_on_success = True

    def compute_reward(self, achieved_goal, desired_goal):
        return jnp.where(self.is_success(achieved_goal, desired_goal), 0.0, -2.0).astype(jnp.float32)

    def is_success(self, achieved_goal, desired_goal):
        return jnp.abs(achieved_goal - desired_goal)[..., 0] <= RADIUS

    def _state(self, x, goal, key, step, reward, terminated):
        obs = {"observation": x, "achieved_goal": x, "desired_goal": goal}
        zero = jnp.zeros((), jnp.float32)
        return EnvState(
            data=x,
            obs=obs,
            reward=reward,
            terminated=terminated,
            truncated=(step >= self.episode_length) & ~terminated,
            step=step,
            key=key,
            info={"is_success": self.is_success(x, goal), "nonfinite": jnp.zeros((), bool)},
            metrics={"distance": jnp.abs(x - goal)[0], "nonfinite_action": zero, "physics_overflow": zero},
        )

    def reset(self, key):
        key, k_x, k_goal = jax.random.split(key, 3)
        x = jax.random.uniform(k_x, (1,), minval=-1.0, maxval=1.0)
        goal = jax.random.uniform(k_goal, (1,), minval=-1.0, maxval=1.0)
        return self._state(x, goal, key, jnp.zeros((), jnp.int32), jnp.zeros((), jnp.float32), jnp.zeros((), bool))

    def step(self, state, action):
        goal = state.obs["desired_goal"]
        x = jnp.clip(state.data + 0.25 * jnp.clip(action, -1.0, 1.0), -1.0, 1.0)
        done = self.is_success(x, goal)
        return self._state(x, goal, state.key, state.step + 1, self.compute_reward(x, goal), done)


def _cfg():
    # the env section is the point task's: nothing of it reaches LineReach, whose own members decide
    return build_config(
        {
            "env": {"task": "point"},
            "agent": {"algo": "sac", "hidden_sizes": [32, 32]},
            "train": dict(num_envs=8, total_env_steps=4000, batch_size=64, buffer_size=4000, learning_starts=200,
                          updates_per_env_step=0.5, eval_every=480, eval_episodes=64),
        }
    )  # fmt: skip


def test_her_relabels_with_the_envs_own_reward():
    env = LineReach()
    T = env.episode_length
    buf = rb.init(4 * T, 1, T, 1, 1, 1)
    ag = jnp.linspace(-1.0, 1.0, 4 * (T + 1)).reshape(4, T + 1, 1)
    buf = buf.replace(ag=ag, dg=jnp.full((4, 1), 5.0), length=jnp.full((4,), T, jnp.int32))
    batch, info = her.sample(buf, jax.random.PRNGKey(0), 512, env, "future", 1.0)
    reward = np.asarray(batch.reward)
    assert set(np.unique(reward)) <= {0.0, -2.0} and (reward == 0.0).any() and (reward == -2.0).any()
    np.testing.assert_array_equal(np.asarray(batch.discount) == 0.0, reward == 0.0)  # terminal where reached


def test_sac_with_her_learns_a_goal_env_of_its_own():
    cfg = _cfg()
    trainer = make_train(cfg.train, LineReach(), make_agent(cfg.agent))
    ts = jax.jit(trainer.prefill)(jax.jit(trainer.init)(jax.random.PRNGKey(0)))
    chunk, evaluate = jax.jit(trainer.train_chunk), jax.jit(trainer.evaluate)
    before = float(evaluate(ts.agent, jax.random.PRNGKey(1))["eval_success"])
    for i in range(3):
        ts, m, _ = chunk(ts, jax.random.PRNGKey(2), i)
    after = float(evaluate(ts.agent, jax.random.PRNGKey(1))["eval_success"])
    assert float(m["batch_reward"]) < 0.0 and float(m["physics_overflows"]) == 0.0
    assert after >= 0.9 and after > before + 0.3, (before, after)
