"""One training loop for every algorithm: rollouts, buffer, HER and gradient steps in one compiled chunk.

``make_train(cfg, env, agent)`` returns pure functions; the caller jits (and vmaps over seeds):

    init(key)              -> TrainState
    prefill(ts)            -> TrainState        random actions until ``learning_starts`` transitions
    train_chunk(ts)        -> (TrainState, metrics)   ``chunk_steps`` vector env steps, each followed
                                                      by ``updates_per_step`` gradient steps
    evaluate(agent, key)   -> metrics           deterministic policy, ``eval_episodes`` episodes
    train_chunk_eval(ts, key) -> (TrainState, metrics, eval metrics)   train_chunk, and evaluate(ts.agent,
                                                      key) of the policy it starts from, done during it
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
from flax import struct

from agents import buffer as rb
from agents import her
from agents.types import Spec
from mjx_push.types import EnvState
from mjx_push.wrappers import VecEnv, select_slots


@dataclasses.dataclass(frozen=True)
class LoopConfig:
    num_envs: int = 16  # environments stepped in parallel per seed
    num_seeds: int = 1  # independent agents trained by one program (vmapped)
    total_env_steps: int = 500_000  # env transitions per seed (report: 5e5)
    batch_size: int = 512  # transitions per gradient step
    buffer_size: int = 1_000_000  # replay capacity per seed, transitions
    learning_starts: int = 1000  # random-action transitions collected before learning
    updates_per_env_step: float = 1.0  # gradient steps per env transition (update-to-data ratio)
    eval_every: int = 2000  # env steps per seed between evaluations (one compiled chunk)
    eval_episodes: int = 100  # deterministic episodes per evaluation
    her_strategy: str = "future"  # future | final | episode | none
    n_sampled_goal: int = 4  # HER relabels per real transition (relabel prob k/(k+1))
    num_devices: int = 1  # devices to train data-parallel over (agents.parallel); 0 = all local devices
    update_unroll: int = 1  # gradient steps per iteration of the compiled update loop (lax.scan unroll)
    matmul_precision: str = "default"  # float32 matmuls: default | bfloat16 | tensorfloat32 | float32
    update_metrics: str = "mean"  # mean (of every gradient step) | last (last step only: fewer ops, longer compile)
    eval_in_chunk: bool = False  # evaluate each policy during the next chunk, its eval envs stepped with the training envs


def chunk_steps(cfg: LoopConfig) -> int:
    """Vector env steps per compiled chunk (>= 1)."""
    return max(1, round(cfg.eval_every / cfg.num_envs))


def updates_per_step(cfg: LoopConfig) -> int:
    """Gradient steps after each vector env step."""
    return max(1, round(cfg.updates_per_env_step * cfg.num_envs))


def prefill_steps(cfg: LoopConfig, episode_length: int) -> int:
    """Vector env steps of random actions before learning.

    At least ``learning_starts`` transitions, and at least one episode length, so that every
    slot has finished an episode (only finished episodes can be sampled).
    """
    return max(-(-cfg.learning_starts // cfg.num_envs), episode_length)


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
    cfg: LoopConfig
    init: Callable
    prefill: Callable
    train_chunk: Callable
    evaluate: Callable
    venv: Any
    spec: Spec
    train_chunk_eval: Callable


def eval_extra_steps(n_chunk: int, episode_length: int):
    """(q, r): train_chunk_eval steps its eval envs q more times after every vector env step (alone,
    not riding along), and once more after each of the first r, so that its episodes end inside the
    chunk when the chunk has fewer vector steps than an episode: n_chunk + q * n_chunk + r >= T."""
    return divmod(max(0, episode_length - n_chunk), n_chunk)


def _policy_input(obs: dict) -> jax.Array:
    return jnp.concatenate([obs["observation"], obs["desired_goal"]], axis=-1)


def param_health(agent_state) -> dict:
    """Cheap end-of-chunk checks of the learned state, read by the runner before it saves.

    param_norm: global L2 norm of the online and target network parameters (inf/NaN if any is).
    nonfinite_params: number of non-finite entries in any float leaf of the agent state
    (parameters, optimizer moments, entropy coefficient, normalizer statistics).
    """
    nets = [agent_state.actor_params, agent_state.critic_params, agent_state.target_actor_params,
            agent_state.target_critic_params]
    sq = [jnp.sum(jnp.square(x.astype(jnp.float32))) for x in jax.tree.leaves(nets)]
    floats = [x for x in jax.tree.leaves(agent_state) if jnp.issubdtype(x.dtype, jnp.floating)]
    bad = sum(jnp.sum(~jnp.isfinite(x)).astype(jnp.float32) for x in floats)
    return {"param_norm": jnp.sqrt(sum(sq)), "nonfinite_params": jnp.asarray(bad, jnp.float32)}


UPDATE_METRICS = ("mean", "last")


def make_update(cfg: LoopConfig, env_cfg, agent, n_updates: int) -> Callable:
    """update(agent_state, buffer, key, relabel_prob) -> (agent_state, metrics): ``n_updates``
    sequential HER batches + gradient steps in ``lax.scan`` (unrolled ``cfg.update_unroll``
    times). relabel_prob: f32 scalar (TrainState.relabel_prob).

    cfg.update_metrics "mean": the metrics are means over the steps. "last": the first n-1 steps
    run without metrics and the last one, traced separately, gives them, so the n-1 skip the
    reductions only metrics need (losses, gradient norms, batch means); the update's graph is then
    traced twice (about 25% more compile time on the CPU tests). Same parameters either way."""

    def step(a, k, buf, relabel_prob, cdf):
        k_batch, k_upd = jax.random.split(k)
        batch, _ = her.sample(buf, k_batch, cfg.batch_size, env_cfg, cfg.her_strategy, relabel_prob, cdf)
        a, m = agent.update(a, batch, k_upd)
        return a, {**m, "batch_reward": jnp.mean(batch.reward), "batch_terminal": 1.0 - jnp.mean(batch.discount)}

    def scan(fn, a, keys):
        return jax.lax.scan(fn, a, keys, unroll=max(1, min(cfg.update_unroll, keys.shape[0])))

    def update(agent_state, buf, key, relabel_prob):
        cdf = rb.row_cdf(buf)  # the buffer does not change during these steps
        keys = jax.random.split(key, n_updates)
        if cfg.update_metrics == "mean":
            agent_state, m = scan(lambda a, k: step(a, k, buf, relabel_prob, cdf), agent_state, keys)
            return agent_state, jax.tree.map(jnp.mean, m)
        if n_updates > 1:  # "last": metrics unused in these n-1 steps, so traced away
            agent_state, _ = scan(lambda a, k: (step(a, k, buf, relabel_prob, cdf)[0], None), agent_state, keys[:-1])
        return step(agent_state, keys[-1], buf, relabel_prob, cdf)

    return update


def make_train(cfg: LoopConfig, env, agent) -> Trainer:
    venv = VecEnv(env, cfg.num_envs)
    spec = Spec(env.observation_size + env.goal_size, env.action_size)
    n_chunk, n_upd = chunk_steps(cfg), updates_per_step(cfg)

    def init(key):
        k_env, k_agent, k_loop = jax.random.split(key, 3)
        buf = rb.init(cfg.buffer_size, cfg.num_envs, env.episode_length, env.observation_size, env.goal_size, env.action_size)
        zero = jnp.zeros((), jnp.int32)
        relabel_prob = jnp.asarray(her.relabel_prob_for(cfg.n_sampled_goal), jnp.float32)
        return TrainState(venv.reset(k_env), buf, agent.init(k_agent, spec), k_loop, zero, zero, relabel_prob)

    def env_step(ts: TrainState, action, nxt):
        """ts after the vector env step ``action``, which reached ``nxt``: buffer, counters, stats."""
        done = nxt.terminated | nxt.truncated
        buf = rb.add(ts.buffer, ts.env.obs, action, nxt.info["final_obs"], done, nxt.info["nonfinite"])
        stats = {
            "episodes": jnp.sum(done).astype(jnp.float32),
            "successes": jnp.sum(done & nxt.info["is_success"]).astype(jnp.float32),
            "nonfinite": jnp.sum(nxt.info["nonfinite"]).astype(jnp.float32),
            "nonfinite_actions": jnp.sum(nxt.metrics["nonfinite_action"]).astype(jnp.float32),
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

    update = make_update(cfg, env.cfg, agent, n_upd)

    def train_step(ts: TrainState, step_envs):
        """One vector env step and its gradient steps. ``step_envs(env_state, action) -> (next env state,
        aux)`` takes the env step; returns (ts, metrics, aux)."""
        key, k_act, k_upd = jax.random.split(ts.key, 3)
        action = agent.act(ts.agent, _policy_input(ts.env.obs), k_act, False)
        nxt, aux = step_envs(ts.env, action)
        ts, stats = env_step(ts.replace(key=key), action, nxt)
        agent_state, m = update(ts.agent, ts.buffer, k_upd, ts.relabel_prob)
        ts = ts.replace(agent=agent_state, grad_steps=ts.grad_steps + n_upd)
        return ts, {**m, **stats}, aux

    def chunk_metrics(ts: TrainState, m):
        sums = {k: jnp.sum(m[k]) for k in ("episodes", "successes", "nonfinite", "nonfinite_actions")}
        means = {k: jnp.mean(v) for k, v in m.items() if k not in sums}
        return {
            **means,
            "train_episodes": sums["episodes"],
            "train_success": sums["successes"] / jnp.maximum(sums["episodes"], 1.0),
            "nonfinite_episodes": sums["nonfinite"],
            "nonfinite_actions": sums["nonfinite_actions"],
            **param_health(ts.agent),
            "env_steps": ts.env_steps,
            "grad_steps": ts.grad_steps,
            "buffer_size": rb.size(ts.buffer),
        }

    def train_chunk(ts: TrainState):
        ts, m = jax.lax.scan(lambda ts, _: train_step(ts, lambda s, a: (venv.step(s, a), None))[:2], ts, None,
                             length=n_chunk)
        return ts, chunk_metrics(ts, m)

    # Evaluation: eval_episodes episodes of the deterministic policy; finished episodes stay frozen.
    def eval_start(key):
        n = cfg.eval_episodes
        return jax.vmap(env.reset)(jax.random.split(key, n)), jnp.zeros((n,), bool), jnp.zeros((n,), bool)

    def eval_action(agent_state, ev, key):
        return agent.act(agent_state, _policy_input(ev[0].obs), key, True)

    def eval_advance(ev, nxt):
        state, done, success = ev
        success = success | (~done & nxt.info["is_success"])
        return select_slots(done, state, nxt), done | nxt.terminated | nxt.truncated, success

    def eval_alone(agent_state, ev, key):
        return eval_advance(ev, jax.vmap(env.step)(ev[0], eval_action(agent_state, ev, key)))

    def eval_metrics(ev):
        state, _, success = ev
        dist = jnp.linalg.norm(state.obs["achieved_goal"] - state.obs["desired_goal"], axis=-1)
        return {"eval_success": jnp.mean(success.astype(jnp.float32)), "eval_final_distance": jnp.mean(dist)}

    def evaluate(agent_state, key):
        ev = jax.lax.scan(lambda ev, _: (eval_alone(agent_state, ev, key), None), eval_start(key), None,
                          length=env.episode_length)[0]
        return eval_metrics(ev)

    q, r = eval_extra_steps(n_chunk, env.episode_length)

    def train_chunk_eval(ts: TrainState, key):
        policy = ts.agent  # the policy this chunk starts from is the one evaluated

        def body(carry, j):
            ts, ev = carry

            # the training envs and the eval envs in one env.step call
            ts, m, ev_nxt = train_step(ts, lambda s, a: venv.step_with(s, a, ev[0], eval_action(policy, ev, key)))
            ev = eval_advance(ev, ev_nxt)
            for _ in range(q):
                ev = eval_alone(policy, ev, key)
            if r:  # a host round trip on a GPU, for r eval steps fewer than always q + 1
                ev = jax.lax.cond(j < r, lambda ev: eval_alone(policy, ev, key), lambda ev: ev, ev)
            return (ts, ev), m

        (ts, ev), m = jax.lax.scan(body, (ts, eval_start(key)), jnp.arange(n_chunk))
        return ts, chunk_metrics(ts, m), eval_metrics(ev)

    return Trainer(cfg, init, prefill, train_chunk, evaluate, venv, spec, train_chunk_eval)
