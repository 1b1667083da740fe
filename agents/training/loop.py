"""One training loop for every algorithm: rollouts, buffer, HER, gradient steps and the evaluation in one compiled
chunk. ``make_train(cfg, env, agent, evaluation)`` returns a ``Trainer`` of one seed's pure functions;
``agents.training.parallel.over_devices`` takes it over seeds and devices, the caller jits."""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
from flax import struct

from agents.algos import common
from agents.algos.types import Spec
from agents.config import TrainConfig, traced
from agents.replay import buffer as rb
from agents.replay import her
from agents.training import evaluation as ev
from agents.training.evaluation import policy_input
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
    lanes: Any = None  # evaluation.Lanes in flight (evaluation overlap), else None


def set_hparams(ts: TrainState, values) -> TrainState:
    """A vmapped TrainState, (S, ...) or (D, S, ...), with per-seed values {name: (S,)} where ``traced`` puts them."""
    agent, own = {}, {}
    for name, v in dict(values).items():
        into, x = traced(name, v)
        if into == "agent":
            agent[name] = jnp.asarray(x, jnp.float32)
        else:
            own[into] = jnp.broadcast_to(jnp.asarray(x, jnp.float32), getattr(ts, into).shape)
    return ts.replace(agent=common.set_hparams(ts.agent, agent), **own)


class Trainer(NamedTuple):
    """The loop's pure functions, before ``jax.jit``: one seed's on one device (``make_train``), or the same calls
    over (S,) seeds on a device set (``agents.training.parallel.over_devices``: every state, key and metric with a
    leading seed axis, the chunk index shared)."""

    init: Callable  # key -> TrainState
    prefill: Callable  # TrainState -> TrainState: random actions until learning_starts transitions
    # (TrainState, eval key, chunk index) -> (TrainState, metrics, evaluation metrics or None): chunk_steps vector
    # steps, each with its gradient steps, and the evaluation that ends in this chunk (agents.training.evaluation)
    train_chunk: Callable
    evaluate: Callable  # (agent state, key) -> metrics: eval_episodes deterministic episodes
    confirm: Callable  # (agent state, key) -> metrics: stop_confirm_episodes deterministic episodes
    drain: Callable | None  # TrainState -> metrics (L,): the evaluations in flight run whole; None unless overlap
    venv: Any  # the VecEnv of train.num_envs slots (one device's)
    spec: Spec  # the agent's input and action sizes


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


# the most transitions ``make_update`` draws ahead of its gradient steps (about 80 MB per seed at push's sizes);
# past it each gradient step draws its own batch
SAMPLE_AHEAD_MAX = 1 << 18


def draws_ahead(cfg: TrainConfig, n_updates: int) -> bool:
    """Whether ``make_update`` draws the HER batches of ``n_updates`` gradient steps ahead (its default)."""
    return n_updates * cfg.batch_size <= SAMPLE_AHEAD_MAX


def make_update(
    cfg: TrainConfig, env, agent, n_updates: int, ahead: bool | None = None, metrics: str = "sampled"
) -> Callable:
    """update(agent_state, buffer, key, relabel_prob) -> (agent_state, metrics): ``n_updates`` sequential HER
    batches and gradient steps in a ``lax.scan`` of groups of ``cfg.update_unroll`` steps. The buffer does not
    change during them, so the batches are drawn ahead, all in one vmapped call, when ``ahead`` (default:
    ``draws_ahead``, at most SAMPLE_AHEAD_MAX transitions): the same keys and the same batches as drawn step by step.
    ``metrics``: ``sampled`` (the mean of each group's last step's metrics; the other steps' are never computed,
    which leaves their reductions out of the compiled step) or ``all`` (the mean over every step). Either way the
    same gradient steps, to float rounding (without the metrics' ops XLA may fuse a step otherwise)."""
    if metrics not in ("sampled", "all"):
        raise ValueError(f"metrics={metrics!r} is not allowed; choose one of ('sampled', 'all')")
    if ahead is None:
        ahead = draws_ahead(cfg, n_updates)
    unroll = max(1, min(cfg.update_unroll, n_updates))
    n_groups, rest = divmod(n_updates, unroll)

    def draw(k, buf, relabel_prob, cdf):
        batch, _ = her.sample(buf, k, cfg.batch_size, env, cfg.her_strategy, relabel_prob, cdf, cfg.her_terminal)
        return batch

    def learn(a, batch, k):
        a, m = agent.update(a, batch, k)
        return a, {**m, "batch_reward": jnp.mean(batch.reward), "batch_terminal": 1.0 - jnp.mean(batch.discount)}

    def update(agent_state, buf, key, relabel_prob):
        cdf = rb.row_cdf(buf)  # the buffer does not change during these steps
        k_batch, k_upd = jnp.moveaxis(jax.vmap(jax.random.split)(jax.random.split(key, n_updates)), 1, 0)
        if ahead:
            xs = (jax.vmap(lambda k: draw(k, buf, relabel_prob, cdf))(k_batch), k_upd)
        else:
            xs = (k_batch, k_upd)

        def step(a, x):
            batch = x[0] if ahead else draw(x[0], buf, relabel_prob, cdf)
            return learn(a, batch, x[1])

        def group(a, xg):
            """The group's steps in order: every step's metrics (``all``) or its last step's."""
            ms = []
            for i in range(jax.tree.leaves(xg)[0].shape[0]):
                a, m = step(a, jax.tree.map(lambda v: v[i], xg))
                ms.append(m)
            if metrics == "all":
                return a, jax.tree.map(lambda *v: jnp.stack(v), *ms)
            return a, jax.tree.map(lambda v: v[None], ms[-1])

        head = jax.tree.map(lambda v: v[: n_groups * unroll].reshape((n_groups, unroll) + v.shape[1:]), xs)
        agent_state, m = jax.lax.scan(group, agent_state, head)
        m = jax.tree.map(lambda v: v.reshape((-1,) + v.shape[2:]), m)
        if rest:
            agent_state, m_rest = group(agent_state, jax.tree.map(lambda v: v[n_groups * unroll :], xs))
            m = jax.tree.map(lambda u, w: jnp.concatenate([u, w]), m, m_rest)
        return agent_state, jax.tree.map(lambda v: jnp.mean(v, axis=0), m)

    return update


def make_train(cfg: TrainConfig, env, agent, evaluation: str = "after", merge_lanes: bool = True) -> Trainer:
    """The pure functions of one seed's training on one device (``over_devices`` takes them over seeds, the caller
    jits them); ``evaluation``: overlap | after | none (agents.training.evaluation); ``merge_lanes``: overlap's
    lanes step in the training envs' physics batch (``VecEnv.step``'s merge: for an accelerator), else in a batch
    of their own."""
    if evaluation not in ev.MODES + ("none",):
        raise ValueError(f"evaluation={evaluation!r} is not allowed; choose one of {ev.MODES + ('none',)}")
    venv = VecEnv(env, cfg.num_envs)
    spec = Spec(env.observation_size + env.goal_size, env.action_size)
    n_chunk, n_upd = chunk_steps(cfg), updates_per_step(cfg)
    n_lanes = ev.lanes_for(n_chunk, env.episode_length)
    episodes = cfg.eval_episodes

    def init(key):
        k_env, k_agent, k_loop = jax.random.split(key, 3)
        buf = rb.init(
            cfg.buffer_size, cfg.num_envs, env.episode_length, env.observation_size, env.goal_size, env.action_size
        )
        zero = jnp.zeros((), jnp.int32)
        p = jnp.asarray(her.relabel_prob(cfg.n_sampled_goal), jnp.float32)
        agent_state = agent.init(k_agent, spec)
        lanes = None
        if evaluation == "overlap":  # placeholders (chunk -1): real episodes of a zero policy, never reported
            params = jax.tree.map(jnp.zeros_like, agent.policy_params(agent_state))
            one = ev.start_lane(env, episodes, params, jax.random.fold_in(key, LANE_FOLD), -1)
            lanes = jax.tree.map(lambda x: jnp.concatenate([x] * n_lanes), one)
        return TrainState(venv.reset(k_env), buf, agent_state, k_loop, zero, zero, p, lanes)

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

    def train_step(ts: TrainState, lanes):
        """One vector env step and its gradient steps; ``lanes`` (or None) ride in the step's physics batch."""
        key, k_act, k_upd = jax.random.split(ts.key, 3)
        action = agent.act(ts.agent, policy_input(ts.env.obs), k_act, False)
        if lanes is None:
            nxt = venv.step(ts.env, action)
        else:
            nxt, rode = venv.step(ts.env, action, ev.riders(agent, lanes), merge_lanes)
            lanes = ev.ride(lanes, rode)
        ts, stats = env_step(ts.replace(key=key), action, nxt)
        ts = jax.lax.optimization_barrier(ts)
        agent_state, m = jax.lax.optimization_barrier(update(ts.agent, ts.buffer, k_upd, ts.relabel_prob))
        ts = ts.replace(agent=agent_state, grad_steps=ts.grad_steps + n_upd)
        return (ts, lanes), {**m, **stats}

    def steps(ts: TrainState, lanes, length: int):
        """``length`` train steps with ``lanes`` riding: (ts, lanes, per-step metrics (length, ...))."""
        (ts, lanes), m = jax.lax.scan(lambda c, _: train_step(*c), (ts, lanes), None, length=length)
        return ts, lanes, m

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

    evaluate_policy = ev.make_evaluate_policy(env, agent, episodes)

    def train_chunk(ts: TrainState, eval_key, chunk):
        ts, lanes, m = steps(ts, ts.lanes, n_chunk)  # every lane rides every step (an ended episode stays ended)
        m = jax.lax.optimization_barrier(chunk_metrics(ts, m))
        if evaluation != "overlap":
            done = None if evaluation == "none" else evaluate_policy(agent.policy_params(ts.agent), eval_key, chunk)
            return ts, m, done
        done = jax.tree.map(lambda x: x[-1], ev.lane_metrics(lanes))  # the oldest lane has ridden its T steps
        new = ev.start_lane(env, episodes, agent.policy_params(ts.agent), eval_key, chunk)
        return ts.replace(lanes=ev.join(new, ev.take(lanes, 0, n_lanes - 1))), m, done

    def evaluate(agent_state, key):
        return evaluate_policy(agent.policy_params(agent_state), key, -1)

    confirm_policy = ev.make_evaluate_policy(env, agent, max(cfg.stop_confirm_episodes, 1))

    def confirm(agent_state, key):
        return confirm_policy(agent.policy_params(agent_state), key, -1)

    drain = None
    if evaluation == "overlap":
        run_lanes = ev.make_drain(env, agent, episodes)
        drain = lambda ts: run_lanes(ts.lanes)
    return Trainer(init, prefill, train_chunk, evaluate, confirm, drain, venv, spec)


LANE_FOLD = 104729  # the placeholder lanes' resets: the seed key folded with this (no training key is used)
