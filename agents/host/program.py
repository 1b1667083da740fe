"""The one doorway from a Config to a training program: ``build_program(cfg)``, the one object the host calls; its
jitted ``init``, ``prefill``, ``train_chunk``, ``drain``, ``evaluate`` and ``confirm`` see (S,) seeds whether they
run on one device or data-parallel on several. ``state_template(cfg)``: a run's state, from the same verbs."""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any, Callable, List, NamedTuple, Optional

import jax
import jax.numpy as jnp
from jax.sharding import AbstractMesh, Mesh, SingleDeviceSharding

from agents.algos import Agent, make_agent
from agents.config import Config, TrainConfig, swept
from agents.host.compile import compiler_options
from agents.training.evaluation import lanes_for
from agents.training.loop import Trainer, chunk_steps, make_train, prefill_steps, set_hparams
from agents.training.parallel import AXIS, over_devices, per_device, state_sharding
from mjx_push import make_env

EVAL_SEED_OFFSET = 1_000_003  # evaluation keys: PRNGKey(seed + this), folded with chunk and seed
CONFIRM_FOLD = 7  # a stop's confirming evaluation: the chunk's evaluation keys folded with this


class Program(NamedTuple):
    """A run's verbs over (S,) seeds, built once for its devices and jitted (``build_program``), with the keys and
    counts the host reads around them; ``agents.host.compile.Compiles(program).wait()`` is the same record with
    init, prefill, train_chunk and drain compiled."""

    cfg: Config  # resolved: train.num_devices and train.evaluation as they are here
    devices: List[Any]
    env: Any  # the single-instance env
    agent: Agent  # the agent's pure functions (one device's)
    trainer: Trainer  # one seed's pure loop functions on one device (its venv, spec), for tools that time pieces
    init: Callable  # seed keys (S, 2) -> TrainState
    prefill: Callable  # donating: TrainState -> TrainState
    # donating: (TrainState, eval keys (S, 2), chunk) -> (TrainState, metrics (S,), evaluation (S,) or None)
    train_chunk: Callable
    drain: Optional[Callable]  # TrainState -> evaluation (S, L) of the lanes in flight; None unless overlap
    evaluate: Callable  # (agent states, eval keys (S, 2)) -> metrics (S,)
    confirm: Callable  # the same with train.stop_confirm_episodes episodes (compiled where a stop needs it)
    # () -> ShapeDtypeStructs, shardings included, of init(seed_keys())'s TrainState: what the other verbs take
    state_shapes: Callable

    def seed_keys(self) -> jax.Array:
        return seed_keys(self.cfg.seed, self.cfg.train.num_seeds)

    def eval_keys(self, chunk: int) -> jax.Array:
        """The evaluation keys after chunk ``chunk`` (0-based), one per seed."""
        base = jax.random.fold_in(jax.random.PRNGKey(self.cfg.seed + EVAL_SEED_OFFSET), chunk)
        return jax.vmap(lambda s: jax.random.fold_in(base, s))(jnp.arange(self.cfg.train.num_seeds))

    def confirm_keys(self, chunk: int) -> jax.Array:
        """The keys of the evaluation that confirms a stop after chunk ``chunk``: other episodes than eval_keys'."""
        return jax.vmap(lambda k: jax.random.fold_in(k, CONFIRM_FOLD))(self.eval_keys(chunk))

    def eval_lag(self) -> int:
        """Chunks between a policy and the chunk whose end reports its evaluation (0: after; lanes: overlap)."""
        if self.cfg.train.evaluation != "overlap":
            return 0
        return lanes_for(chunk_steps(local_train(self.cfg)), self.env.episode_length)

    def chunk_env_steps(self) -> int:
        return chunk_steps(local_train(self.cfg)) * self.cfg.train.num_envs

    def n_chunks(self) -> int:
        """Chunks of the whole run: the env steps of ``train.total_env_steps`` after the prefill's."""
        prefill = prefill_steps(local_train(self.cfg), self.env.episode_length) * self.cfg.train.num_envs
        return max(1, math.ceil((self.cfg.train.total_env_steps - prefill) / self.chunk_env_steps()))


def seed_keys(seed: int, num_seeds: int) -> jax.Array:
    """One PRNG key per vmapped seed: fold_in(PRNGKey(seed), i)."""
    base = jax.random.PRNGKey(seed)
    return jax.vmap(lambda i: jax.random.fold_in(base, i))(jnp.arange(num_seeds))


def apply_sweep(ts, cfg: Config):
    """A vmapped TrainState ((S, ...) or (D, S, ...)) with each seed's swept values in place."""
    pairs = swept(cfg.sweep)
    return set_hparams(ts, pairs) if pairs else ts


def local_train(cfg: Config) -> TrainConfig:
    """The train settings of one of the run's train.num_devices devices (``per_device``)."""
    return per_device(cfg.train, cfg.train.num_devices)


def resolve_devices(cfg: Config) -> list:
    """The devices a run trains on; ValueError naming a setting that cannot be split over them."""
    available = jax.devices()
    n = len(available) if cfg.train.num_devices == 0 else cfg.train.num_devices
    if n > len(available):
        raise ValueError(
            f"train.num_devices={cfg.train.num_devices!r} is not allowed; only {len(available)} "
            f"device(s) are visible: use 0 (all) or 1..{len(available)}"
        )
    if n > 1:
        per_device(cfg.train, n)
    return available[:n]


def resolve_evaluation(cfg: Config, platform: str) -> str:
    """The loop's evaluation ``train.evaluation`` means on ``platform``: auto is overlap on an accelerator, where a
    batch of more envs costs little more than the training envs' own, and after on the CPU, where it costs as
    many more env steps either way and ``after`` reports each evaluation at once."""
    e = cfg.train.evaluation
    return e if e != "auto" else ("after" if platform == "cpu" else "overlap")


def merges_lanes(platform: str) -> bool:
    """Whether the evaluation's lanes step in the training envs' physics batch on ``platform``: off the CPU, where
    a larger batch costs little more; on the CPU a vmap of their own."""
    return platform != "cpu"


def resolved(cfg: Config, devices: list | None = None) -> Config:
    """``train.num_devices=0`` as the count it means here, ``train.evaluation=auto`` as the mode (the state's layout
    depends on both; config.json stores them so); ``devices``: ``resolve_devices(cfg)``, where the caller has them."""
    t = cfg.train
    devices = devices if devices is not None else resolve_devices(cfg)
    n, mode = len(devices), resolve_evaluation(cfg, devices[0].platform)
    if (n, mode) == (t.num_devices, t.evaluation):
        return cfg
    return dataclasses.replace(cfg, train=dataclasses.replace(t, num_devices=n, evaluation=mode))


def run_verbs(cfg: Config, env, mesh, merge: bool = True):
    """(agent, one seed's Trainer on one device, the run's verbs over (S,) seeds on ``mesh``: that trainer
    ``over_devices``, each seed's swept values set by init) of a ``resolved`` cfg; ``mesh``: its
    train.num_devices devices, or an AbstractMesh of their count where only shapes are wanted."""
    agent = make_agent(cfg.agent, axis_name=None if mesh.size == 1 else AXIS)
    trainer = make_train(local_train(cfg), env, agent, cfg.train.evaluation, merge)
    return agent, trainer, over_devices(trainer, mesh, lambda ts: apply_sweep(ts, cfg))


def init_shapes(init: Callable, cfg: Config, sharding) -> Any:
    """ShapeDtypeStructs of ``init``'s TrainState from the run's seed keys, every leaf laid out by ``sharding``."""
    shapes = jax.eval_shape(init, seed_keys(cfg.seed, cfg.train.num_seeds))
    return jax.tree.map(lambda x: jax.ShapeDtypeStruct(x.shape, x.dtype, sharding=sharding), shapes)


def state_template(cfg: Config):
    """ShapeDtypeStructs of a run's TrainState, (S, ...) or (D, S, ...), on the first device (init's, kept by all):
    the run's own init, traced over an AbstractMesh of its train.num_devices (they need not be here)."""
    d, first = cfg.train.num_devices, jax.devices()[0]
    if d == 0:
        raise ValueError(
            "train.num_devices=0 is not allowed here: the state's layout needs the device count the "
            "run trained with (runs store it in config.json)"
        )
    mode = resolve_evaluation(cfg, first.platform)
    cfg = dataclasses.replace(cfg, train=dataclasses.replace(cfg.train, evaluation=mode))
    _, _, verbs = run_verbs(cfg, make_env(cfg.env), AbstractMesh((d,), (AXIS,)))
    return init_shapes(verbs.init, cfg, SingleDeviceSharding(first))


def build_program(cfg: Config, env=None, devices: list | None = None) -> Program:
    """The run's verbs on ``devices`` (default: ``resolve_devices(cfg)``), built once and jitted; its ``cfg`` is
    ``resolved``. ``env``: the single-instance env, where the caller built it."""
    env = env if env is not None else make_env(cfg.env)
    devices = devices if devices is not None else resolve_devices(cfg)
    cfg = resolved(cfg, devices)
    platform, mesh = devices[0].platform, Mesh(list(devices), (AXIS,))
    agent, trainer, v = run_verbs(cfg, env, mesh, merges_lanes(platform))

    def jit(name, fn, **kw):
        return jax.jit(fn, compiler_options=compiler_options(platform, name), **kw)

    return Program(
        cfg,
        devices,
        env,
        agent,
        trainer,
        init=jit("init", v.init),
        prefill=jit("prefill", v.prefill, donate_argnums=0),
        train_chunk=jit("train_chunk", v.train_chunk, donate_argnums=0),
        drain=None if v.drain is None else jit("evaluate", v.drain),
        evaluate=jit("evaluate", v.evaluate),
        confirm=jit("evaluate", v.confirm),
        state_shapes=functools.partial(init_shapes, v.init, cfg, state_sharding(mesh)),
    )
