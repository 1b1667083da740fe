"""One training loop for every algorithm: rollouts, buffer, HER and gradient steps in one compiled chunk.
``make_train(cfg, env, agent)`` returns a ``Trainer`` of pure functions; the caller jits (and vmaps over seeds)."""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
from flax import struct

from agents.algos.types import Spec
from agents.config import TrainConfig
from agents.replay import buffer as rb
from agents.replay import her
from mjx_push.rollout import rollout, success_and_distance
from mjx_push.types import EnvState
from mjx_push.wrappers import VecEnv


def chunk_steps(c: TrainConfig) -> int:
    """Vector env steps per compiled chunk (>= 1)."""
    return max(1, round(c.eval_every / c.num_envs))


def updates_per_step(c: TrainConfig) -> int:
    """Gradient steps after each vector env step."""
    return max(1, round(c.updates_per_env_step * c.num_envs))


def prefill_steps(c: TrainConfig, episode_length: int) -> int:
    """Vector env steps of random actions: ``learning_starts`` transitions, and at least one whole episode a slot."""
    return max(-(-c.learning_starts // c.num_envs), episode_length)


@struct.dataclass
class TrainState:
    env: EnvState
    buffer: rb.ReplayBuffer
    agent: Any
    key: jax.Array
    env_steps: jax.Array  # int32 transitions collected (this seed)
    grad_steps: jax.Array  # int32 gradient steps taken
    relabel_prob: jax.Array  # f32 HER relabel probability k / (k + 1), traced (per-seed sweeps)


class Trainer(NamedTuple):
    init: Callable  # key -> TrainState
    prefill: Callable  # TrainState -> TrainState: random actions until learning_starts transitions
    train_chunk: Callable  # TrainState -> (TrainState, metrics): chunk_steps vector steps, each + its gradient steps
    evaluate: Callable  # (agent state, key) -> metrics: eval_episodes deterministic episodes
    confirm: Callable  # (agent state, key) -> metrics: stop_confirm_episodes deterministic episodes
    venv: Any  # the VecEnv of train.num_envs slots
    spec: Spec  # the agent's input and action sizes


def policy_input(obs: dict) -> jax.Array:
    """The agent's input: [observation, desired_goal] concatenated. (..., obs_size)."""
    return jnp.concatenate([obs["observation"], obs["desired_goal"]], axis=-1)


def param_health(agent_state) -> dict:
    """End-of-chunk checks the runner reads before saving: param_norm (all networks), nonfinite_params (any leaf)."""
    nets = [
        agent_state.actor_params,
        agent_state.critic_params,
        agent_state.target_actor_params,
        agent_state.target_critic_params,
    ]
    sq = [jnp.sum(jnp.square(x.astype(jnp.float32))) for x in jax.tree.leaves(nets)]
    floats = [x for x in jax.tree.leaves(agent_state) if jnp.issubdtype(x.dtype, jnp.floating)]
    bad = sum(jnp.sum(~jnp.isfinite(x)).astype(jnp.float32) for x in floats)
    return {"param_norm": jnp.sqrt(sum(sq)), "nonfinite_params": jnp.asarray(bad, jnp.float32)}


def make_update(cfg: TrainConfig, env, agent, n_updates: int) -> Callable:
    """update(agent_state, buffer, key, relabel_prob) -> (agent_state, metrics averaged): ``n_updates`` sequential
    HER batches and gradient steps in a ``lax.scan`` unrolled ``cfg.update_unroll`` times."""

    def step(a, k, buf, relabel_prob, cdf):
        k_batch, k_upd = jax.random.split(k)
        batch, _ = her.sample(buf, k_batch, cfg.batch_size, env, cfg.her_strategy, relabel_prob, cdf, cfg.her_terminal)
        a, m = agent.update(a, batch, k_upd)
        return a, {**m, "batch_reward": jnp.mean(batch.reward), "batch_terminal": 1.0 - jnp.mean(batch.discount)}

    def update(agent_state, buf, key, relabel_prob):
        cdf = rb.row_cdf(buf)  # the buffer does not change during these steps
        keys = jax.random.split(key, n_updates)
        agent_state, m = jax.lax.scan(
            lambda a, k: step(a, k, buf, relabel_prob, cdf),
            agent_state,
            keys,
            unroll=max(1, min(cfg.update_unroll, n_updates)),
        )
        return agent_state, jax.tree.map(jnp.mean, m)

    return update


def make_train(cfg: TrainConfig, env, agent) -> Trainer:
    """The pure functions of one seed's training on one device (the caller jits and vmaps them)."""
    venv = VecEnv(env, cfg.num_envs)
    spec = Spec(env.observation_size + env.goal_size, env.action_size)
    n_chunk, n_upd = chunk_steps(cfg), updates_per_step(cfg)

    def init(key):
        k_env, k_agent, k_loop = jax.random.split(key, 3)
        buf = rb.init(
            cfg.buffer_size, cfg.num_envs, env.episode_length, env.observation_size, env.goal_size, env.action_size
        )
        zero = jnp.zeros((), jnp.int32)
        p = jnp.asarray(her.relabel_prob(cfg.n_sampled_goal), jnp.float32)
        return TrainState(venv.reset(k_env), buf, agent.init(k_agent, spec), k_loop, zero, zero, p)

    def env_step(ts: TrainState, action, nxt):
        """ts after the vector env step ``action``, which reached ``nxt``: buffer, counters, stats."""
        done = nxt.terminated | nxt.truncated
        buf = rb.add(ts.buffer, ts.env.obs, action, nxt.info["final_obs"], done, nxt.info["nonfinite"])
        stats = {
            "episodes": jnp.sum(done).astype(jnp.float32),
            "successes": jnp.sum(done & nxt.info["is_success"]).astype(jnp.float32),
            "nonfinite": jnp.sum(nxt.info["nonfinite"]).astype(jnp.float32),
            "nonfinite_actions": jnp.sum(nxt.metrics["nonfinite_action"]).astype(jnp.float32),
            "physics_overflows": jnp.sum(nxt.metrics["physics_overflow"]).astype(jnp.float32),
        }
        return ts.replace(env=nxt, buffer=buf, env_steps=ts.env_steps + cfg.num_envs), stats

    def prefill(ts: TrainState) -> TrainState:
        def body(ts, _):
            key, k_act = jax.random.split(ts.key)
            action = jax.random.uniform(k_act, (cfg.num_envs, env.action_size), minval=-1.0, maxval=1.0)
            ts, _ = env_step(ts.replace(key=key), action, venv.step(ts.env, action))
            return ts, None

        ts, _ = jax.lax.scan(body, ts, None, length=prefill_steps(cfg, env.episode_length))
        return ts

    update = make_update(cfg, env, agent, n_upd)

    def train_step(ts: TrainState, _):
        key, k_act, k_upd = jax.random.split(ts.key, 3)
        action = agent.act(ts.agent, policy_input(ts.env.obs), k_act, False)
        ts, stats = env_step(ts.replace(key=key), action, venv.step(ts.env, action))
        agent_state, m = update(ts.agent, ts.buffer, k_upd, ts.relabel_prob)
        ts = ts.replace(agent=agent_state, grad_steps=ts.grad_steps + n_upd)
        return ts, {**m, **stats}

    def chunk_metrics(ts: TrainState, m):
        sums = {
            k: jnp.sum(m[k]) for k in ("episodes", "successes", "nonfinite", "nonfinite_actions", "physics_overflows")
        }
        means = {k: jnp.mean(v) for k, v in m.items() if k not in sums}
        return {
            **means,
            "train_episodes": sums["episodes"],
            "train_success": sums["successes"] / jnp.maximum(sums["episodes"], 1.0),
            "nonfinite_episodes": sums["nonfinite"],
            "nonfinite_actions": sums["nonfinite_actions"],
            "physics_overflows": sums["physics_overflows"],
            **param_health(ts.agent),
            "env_steps": ts.env_steps,
            "grad_steps": ts.grad_steps,
            "buffer_size": rb.size(ts.buffer),
        }

    def train_chunk(ts: TrainState):
        ts, m = jax.lax.scan(train_step, ts, None, length=n_chunk)
        return ts, chunk_metrics(ts, m)

    evaluate = make_evaluate(env, agent, cfg.eval_episodes)
    confirm = make_evaluate(env, agent, max(cfg.stop_confirm_episodes, 1))
    return Trainer(init, prefill, train_chunk, evaluate, confirm, venv, spec)


def make_evaluate(env, agent, episodes: int) -> Callable:
    """``evaluate(agent state, key) -> metrics``: ``episodes`` episodes of the deterministic policy
    (``mjx_push.rollout``), their success rate and mean final distance to the goal."""

    def evaluate(agent_state, key):
        policy = lambda obs, k: agent.act(agent_state, policy_input(obs), k, True)
        success, dist = success_and_distance(rollout(env, policy, episodes, key))
        return {"eval_success": success, "eval_final_distance": dist}

    return evaluate
