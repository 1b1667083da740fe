"""Every setting of a run: one frozen dataclass tree, each default written once, validated once.

    Config
      env         mjx_push.EnvConfig      the task and its physics (the env package's own dataclass and checks)
      agent       AgentConfig             networks, optimizers, losses (agents.algos)
      train       TrainConfig             envs, seeds, replay, HER, chunks, evaluation (agents.replay.loop)
      checkpoint  CheckpointConfig        how often and what the runner saves (agents.host.checkpoint)
      sweep       SweepConfig             per-seed values of traced hyperparameters (one program, many seeds)
      wandb       WandbConfig             Weights & Biases logging (agents.host.logger)
      seed, run_name                      the run's PRNG seed and label
      out_dir, tensorboard, compile_cache, resume   read by train.py only (HOST_KEYS: not part of a run's identity)

``register()`` stores the tree in Hydra's ConfigStore as the structured config ``schema``, generated
from these dataclasses (so a field added to EnvConfig appears on the command line by itself);
``configs/*.yaml`` hold only group choices and overrides of these defaults. Constructing a dataclass
validates it: a bad value raises ValueError through ``fail`` ("<key>=<value> is not allowed;
<what is allowed>"), an unknown key names the nearest ones (``build``).

Values derived from the config (chunk lengths, gradient steps per env step, the HER relabel
probability, per-device sizes, the exploration noise and target entropy an algorithm uses) are
functions below; nothing is ever written back into a config.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import typing
from typing import Any, List, Mapping, Optional, Tuple

from mjx_push.config import EnvConfig

ALGOS = ("ddpg", "sac", "tqc")
HER_STRATEGIES = ("future", "final", "episode", "none")
HER_TERMINALS = ("relabeled", "stored")
MATMUL_PRECISIONS = ("default", "bfloat16", "tensorfloat32", "float32")
WANDB_MODES = ("offline", "online", "disabled")
MAX_SEED = 2**32 - 1 - 1_000_003  # jax.random.PRNGKey wraps seeds >= 2**32; evaluation uses seed + 1000003

_SAC_TQC = ("sac", "tqc")


def fail(key: str, value, allowed: str):
    """The one config error: names the key, the value as given, and what is allowed."""
    raise ValueError(f"{key}={value!r} is not allowed; {allowed}")


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _need_int(key: str, v, lo: int) -> None:
    if not (_int(v) and v >= lo):
        fail(key, v, f"it must be an integer >= {lo}")


def _need_bool(key: str, v) -> None:
    if not isinstance(v, bool):
        fail(key, v, "it must be true or false")


def _freeze(obj, *names) -> None:
    """YAML/Hydra lists -> tuples (hashable, frozen), in a frozen dataclass's __post_init__."""
    for n in names:
        v = getattr(obj, n)
        if isinstance(v, list):
            object.__setattr__(obj, n, tuple(v))


def _field(default, *algos: str):
    """A field read only by ``algos`` (agents.host.overrides names them for a key another algorithm ignores)."""
    return dataclasses.field(default=default, metadata={"algos": algos} if algos else {})


# ----------------------------------------------------------------------------- agent


@dataclasses.dataclass(frozen=True)
class AgentConfig:
    algo: str = "ddpg"  # ddpg | sac | tqc (configs/algo/ picks it with its own settings)
    hidden_sizes: Tuple[int, ...] = (256, 256, 256)  # units per hidden layer, actor and critic (ReLU)
    actor_lr: float = 1e-3  # Adam learning rate of the actor, per update
    critic_lr: float = 1e-3  # Adam learning rate of the critic(s), per update
    alpha_lr: float = _field(1e-3, *_SAC_TQC)  # Adam learning rate of log(alpha), the entropy coefficient
    gamma: float = 0.95  # discount factor per environment step, in [0, 1]
    tau: float = 0.05  # Polyak step size: target <- tau * online + (1 - tau) * target, in (0, 1]
    # Gaussian action-noise std sigma added to training actions (eq. 8), action units; null = the
    # algorithm's default: 0.2 for DDPG (Table 1), 0.0 for SAC/TQC (their policy samples its own noise).
    exploration_noise: Optional[float] = None
    target_entropy: Optional[float] = _field(None, *_SAC_TQC)  # target entropy, nats; null -> -action_size
    init_alpha: float = _field(1.0, *_SAC_TQC)  # initial entropy coefficient alpha (> 0)
    n_critics: int = _field(2, *_SAC_TQC)  # critics in the ensemble (DDPG always uses 1)
    n_quantiles: int = _field(25, "tqc")  # quantiles per critic, M
    top_quantiles_to_drop: int = _field(2, "tqc")  # target atoms dropped per critic (drops this * n_critics)
    huber_kappa: float = _field(1.0, "tqc")  # quantile Huber threshold kappa, return units
    normalize_obs: bool = True  # normalise agent inputs with running mean/std
    obs_clip: float = 200.0  # raw inputs clipped to +-obs_clip before statistics and normalisation
    norm_clip: float = 5.0  # normalised inputs clipped to +-norm_clip (std units)
    norm_eps: float = 0.01  # floor on the running std, input units
    max_grad_norm: Optional[float] = None  # global-norm gradient clip per optimizer; null = off
    policy_delay: int = 1  # critic updates per actor (and alpha) update
    log_std_min: float = _field(-20.0, *_SAC_TQC)  # lower clip of the actor's log std (SB3 convention)
    log_std_max: float = _field(2.0, *_SAC_TQC)  # upper clip of the actor's log std

    def __post_init__(self):
        _freeze(self, "hidden_sizes")
        _check_agent(self)


def _check_agent(c: AgentConfig) -> None:
    if c.algo not in ALGOS:
        fail("agent.algo", c.algo, f"choose one of {ALGOS}")
    hs = c.hidden_sizes
    if not (isinstance(hs, tuple) and len(hs) >= 1 and all(_int(h) and h >= 1 for h in hs)):
        fail("agent.hidden_sizes", list(hs) if isinstance(hs, tuple) else hs,  # as given on the command line
             "it must be a non-empty list of integers >= 1")
    for name in ("actor_lr", "critic_lr", "alpha_lr", "init_alpha", "huber_kappa", "obs_clip", "norm_clip", "norm_eps"):
        v = getattr(c, name)
        if not (_num(v) and v > 0):
            fail(f"agent.{name}", v, "it must be a finite number > 0")
    if not (_num(c.gamma) and 0.0 <= c.gamma <= 1.0):
        fail("agent.gamma", c.gamma, "it must be a number in [0, 1]")
    if not (_num(c.tau) and 0.0 < c.tau <= 1.0):
        fail("agent.tau", c.tau, "it must be a number in (0, 1]")
    if c.exploration_noise is not None and not (_num(c.exploration_noise) and c.exploration_noise >= 0):
        fail("agent.exploration_noise", c.exploration_noise,
             "it must be null (the algorithm's default: DDPG 0.2, SAC/TQC 0) or a finite number >= 0")
    if c.target_entropy is not None and not _num(c.target_entropy):
        fail("agent.target_entropy", c.target_entropy, "it must be null (-> -action_size) or a finite number")
    _need_int("agent.n_critics", c.n_critics, 1)
    _need_int("agent.n_quantiles", c.n_quantiles, 1)
    if not (_int(c.top_quantiles_to_drop) and 0 <= c.top_quantiles_to_drop < c.n_quantiles):
        fail("agent.top_quantiles_to_drop", c.top_quantiles_to_drop,
             f"it must be an integer in [0, n_quantiles - 1] = [0, {c.n_quantiles - 1}]")
    _need_bool("agent.normalize_obs", c.normalize_obs)
    if c.max_grad_norm is not None and not (_num(c.max_grad_norm) and c.max_grad_norm > 0):
        fail("agent.max_grad_norm", c.max_grad_norm, "it must be null (off) or a finite number > 0")
    _need_int("agent.policy_delay", c.policy_delay, 1)
    if not _num(c.log_std_min):
        fail("agent.log_std_min", c.log_std_min, "it must be a finite number")
    if not (_num(c.log_std_max) and c.log_std_max > c.log_std_min):
        fail("agent.log_std_max", c.log_std_max, f"it must be a finite number > log_std_min={c.log_std_min}")


# Hyperparameters each algorithm reads from its state rather than from the static config, so that
# vmapped seeds can train with different values in one program (SweepConfig). They start as the
# config's values.
HPARAMS = {
    "ddpg": ("actor_lr", "critic_lr", "gamma", "tau", "exploration_noise"),
    "sac": ("actor_lr", "critic_lr", "alpha_lr", "gamma", "tau", "exploration_noise"),
    "tqc": ("actor_lr", "critic_lr", "alpha_lr", "gamma", "tau", "exploration_noise"),
}
DEFAULT_EXPLORATION_NOISE = {"ddpg": 0.2, "sac": 0.0, "tqc": 0.0}


def exploration_noise(c: AgentConfig) -> float:
    """The action-noise std a config means: its own, or the algorithm's default."""
    return DEFAULT_EXPLORATION_NOISE[c.algo] if c.exploration_noise is None else float(c.exploration_noise)


def hparam_values(c: AgentConfig) -> dict:
    """{name: float} of the traced hyperparameters of c.algo at their config values."""
    return {k: exploration_noise(c) if k == "exploration_noise" else float(getattr(c, k)) for k in HPARAMS[c.algo]}


def target_entropy(c: AgentConfig, action_size: int) -> float:
    """SAC/TQC target entropy in nats: c.target_entropy, or -action_size when null."""
    return float(-action_size) if c.target_entropy is None else float(c.target_entropy)


def agent_keys(algo: str) -> Tuple[str, ...]:
    """The agent.* keys ``algo`` reads."""
    return tuple(f.name for f in dataclasses.fields(AgentConfig) if algo in f.metadata.get("algos", ALGOS))


# ----------------------------------------------------------------------------- train


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    num_envs: int = 16  # environments stepped in parallel per seed
    num_seeds: int = 1  # independent agents trained by one program (vmapped)
    total_env_steps: int = 500_000  # env transitions per seed (Table 1: 5e5)
    batch_size: int = 512  # transitions per gradient step (Table 1)
    buffer_size: int = 1_000_000  # replay capacity per seed, transitions (Table 1: 1e6)
    learning_starts: int = 1000  # random-action transitions collected before learning
    updates_per_env_step: float = 1.0  # gradient steps per env transition (update-to-data ratio; Table 1: 1)
    eval_every: int = 2000  # env steps per seed between evaluations (one compiled chunk; Table 1: 2000)
    eval_episodes: int = 100  # deterministic episodes per evaluation
    her_strategy: str = "future"  # future | final | episode | none
    n_sampled_goal: int = 4  # HER relabels per real transition (Table 1: 4); relabel prob k/(k+1); 0 = none
    stop_at_success: Optional[float] = None  # end the run once the mean eval success is >= this in stop_patience
    #                                          evaluations in a row (recorded in summary.json); null = train to the end
    stop_patience: int = 3  # consecutive evaluations at or above stop_at_success that end the run
    her_terminal: str = "relabeled"  # relabeled: a sample is terminal where it reaches its (relabeled) goal |
    #                                  stored: it keeps its episode's own termination (Stable-Baselines3 2.2.1's rule)
    num_devices: int = 1  # devices to train data-parallel over; 0 = all local devices
    update_unroll: int = 1  # gradient steps per iteration of the compiled update loop (lax.scan unroll; speed only)
    matmul_precision: str = "default"  # float32 matmuls: default (GPU: TF32) | bfloat16 | tensorfloat32 | float32

    def __post_init__(self):
        _check_train(self)


def _check_train(c: TrainConfig) -> None:
    for key, lo in (("num_envs", 1), ("num_seeds", 1), ("num_devices", 0), ("total_env_steps", 1),
                    ("batch_size", 1), ("buffer_size", 1), ("learning_starts", 0), ("eval_every", 1),
                    ("eval_episodes", 1), ("n_sampled_goal", 0), ("update_unroll", 1), ("stop_patience", 1)):
        _need_int(f"train.{key}", getattr(c, key), lo)
    if c.matmul_precision not in MATMUL_PRECISIONS:
        fail("train.matmul_precision", c.matmul_precision, f"choose one of {MATMUL_PRECISIONS}")
    if c.her_strategy not in HER_STRATEGIES:
        fail("train.her_strategy", c.her_strategy, f"choose one of {HER_STRATEGIES}")
    if c.stop_at_success is not None and not (_num(c.stop_at_success) and 0 < c.stop_at_success <= 1):
        fail("train.stop_at_success", c.stop_at_success, "it must be a number in (0, 1] (a success rate) or null")
    if c.her_terminal not in HER_TERMINALS:
        fail("train.her_terminal", c.her_terminal, f"choose one of {HER_TERMINALS}")
    u = c.updates_per_env_step
    if not (_num(u) and u > 0):
        fail("train.updates_per_env_step", u, "it must be a finite number > 0")
    per_step = u * c.num_envs
    if abs(per_step - round(per_step)) > 1e-6 or round(per_step) < 1:
        fail("train.updates_per_env_step", u,
             f"updates_per_env_step * num_envs ({per_step:g}) must be a whole number >= 1 "
             f"(gradient steps after each step of the {c.num_envs} envs)")
    if c.eval_every < c.num_envs:
        fail("train.eval_every", c.eval_every,
             f"it must be >= train.num_envs ({c.num_envs}): a chunk is at least one step of every env")
    if c.buffer_size < c.batch_size:
        fail("train.buffer_size", c.buffer_size, f"it must be >= train.batch_size ({c.batch_size})")


def chunk_steps(c: TrainConfig) -> int:
    """Vector env steps per compiled chunk (>= 1)."""
    return max(1, round(c.eval_every / c.num_envs))


def updates_per_step(c: TrainConfig) -> int:
    """Gradient steps after each vector env step."""
    return max(1, round(c.updates_per_env_step * c.num_envs))


def prefill_steps(c: TrainConfig, episode_length: int) -> int:
    """Vector env steps of random actions before learning: at least ``learning_starts``
    transitions and at least one episode, so that every slot has finished one (only finished
    episodes can be sampled)."""
    return max(-(-c.learning_starts // c.num_envs), episode_length)


def relabel_prob(n_sampled_goal) -> float:
    """Fraction of relabeled transitions for k sampled goals per real one: k / (k + 1)."""
    return n_sampled_goal / (n_sampled_goal + 1.0)


def per_device(c: TrainConfig, num_devices: int) -> TrainConfig:
    """The train settings one of ``num_devices`` data-parallel devices runs with (a new value, not
    the run's config); raises ValueError naming a setting that does not split evenly."""
    for key in ("num_envs", "batch_size", "eval_episodes"):
        v = getattr(c, key)
        if v % num_devices:
            fail(f"train.{key}", v, f"with {num_devices} devices it must be divisible by {num_devices}")
    n = num_devices
    return dataclasses.replace(
        c, num_envs=c.num_envs // n, batch_size=c.batch_size // n, buffer_size=c.buffer_size // n,
        eval_episodes=c.eval_episodes // n, learning_starts=math.ceil(c.learning_starts / n),
        eval_every=max(1, c.eval_every // n), num_devices=1,
        # the same number of (global-batch) gradient steps after each vector step as on one device
        updates_per_env_step=c.updates_per_env_step * n)


# ----------------------------------------------------------------------------- checkpoint, sweep, wandb


@dataclasses.dataclass(frozen=True)
class CheckpointConfig:
    every_chunks: int = 10  # save after every N chunks (evaluations) and at the end; 0 = only at the end
    keep: int = 3  # checkpoints kept (oldest deleted)
    save_buffer: bool = True  # include replay buffer and env states (exact resume; larger files)

    def __post_init__(self):
        _need_int("checkpoint.every_chunks", self.every_chunks, 0)
        _need_int("checkpoint.keep", self.keep, 1)
        _need_bool("checkpoint.save_buffer", self.save_buffer)


Values = Optional[Tuple[float, ...]]


@dataclasses.dataclass(frozen=True)
class SweepConfig:
    """Per-seed values of hyperparameters the loop and the agents read from their state, so the
    vmapped seeds of one program train with different values: null = not swept, else one value
    per seed (train.num_seeds of them), e.g. sweep.n_sampled_goal=[4,4,0,0]. Settings that change
    shapes are not traceable: sweep those with Hydra multirun (python train.py -m ...)."""

    n_sampled_goal: Values = None  # HER relabels per real transition; 0 = no relabeling (no HER) for that seed
    actor_lr: Values = None  # Adam learning rate of the actor
    critic_lr: Values = None  # Adam learning rate of the critic(s)
    alpha_lr: Values = _field(None, *_SAC_TQC)  # Adam learning rate of log(alpha)
    gamma: Values = None  # discount
    tau: Values = None  # Polyak step size
    exploration_noise: Values = None  # Gaussian action noise added to training actions

    def __post_init__(self):
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if v is None:
                continue
            if isinstance(v, (str, bytes)) or not isinstance(v, (list, tuple)):
                fail(f"sweep.{f.name}", v, "it must be null or a list with one value per seed")
            for i, x in enumerate(v):
                if not _num(x):
                    fail(f"sweep.{f.name}[{i}]", x, "it must be a finite number")
            object.__setattr__(self, f.name, tuple(float(x) for x in v))


def swept(s: SweepConfig) -> Tuple[Tuple[str, Tuple[float, ...]], ...]:
    """((name, per-seed values), ...) of the swept names, sorted by name."""
    return tuple(sorted((f.name, getattr(s, f.name)) for f in dataclasses.fields(s) if getattr(s, f.name) is not None))


def sweep_groups(s: SweepConfig, num_seeds: int) -> List[Tuple[str, List[int]]]:
    """Seeds with the same swept values: [(label like 'n_sampled_goal=0', [seed indices])], in order."""
    pairs = swept(s)
    if not pairs:
        return [("all", list(range(num_seeds)))]
    out: dict = {}
    for i in range(num_seeds):
        out.setdefault(",".join(f"{name}={vals[i]:g}" for name, vals in pairs), []).append(i)
    return list(out.items())


def _check_sweep(s: SweepConfig, agent: AgentConfig, train: TrainConfig) -> None:
    allowed = ("n_sampled_goal",) + HPARAMS[agent.algo]
    for name, vals in swept(s):
        key = f"sweep.{name}"
        if name not in allowed:
            fail(key, list(vals), f"the sweepable names for agent.algo={agent.algo!r} are {list(allowed)} "
                                  "(shape-changing settings: use Hydra multirun, python train.py -m ...)")
        if len(vals) != train.num_seeds:
            fail(key, list(vals), f"it must have one value per seed: {train.num_seeds} values (train.num_seeds), "
                                  f"not {len(vals)}")
        for i, v in enumerate(vals):
            if name == "n_sampled_goal":
                if not v.is_integer() or v < 0:
                    fail(f"{key}[{i}]", v, "it must be an integer >= 0 (0 = no relabeling)")
                continue
            try:  # the agent's own range checks, per value
                dataclasses.replace(agent, **{name: v})
            except ValueError as e:
                fail(f"{key}[{i}]", v, str(e).split("is not allowed; ", 1)[-1])
        if name == "n_sampled_goal" and train.her_strategy == "none":
            fail(key, list(vals), "train.her_strategy is 'none', so no seed relabels: set train.her_strategy=future")


@dataclasses.dataclass(frozen=True)
class WandbConfig:
    enabled: bool = False  # log to Weights & Biases too (needs `pip install wandb`)
    mode: str = "offline"  # offline (files under <run dir>/wandb; `wandb sync` later) | online | disabled
    project: str = "mjx-push"  # W&B project name

    def __post_init__(self):
        _need_bool("wandb.enabled", self.enabled)
        if self.mode not in WANDB_MODES:
            fail("wandb.mode", self.mode, f"choose one of {WANDB_MODES}")


# ----------------------------------------------------------------------------- the root


def _node(cls):
    return dataclasses.field(default_factory=cls)


@dataclasses.dataclass(frozen=True)
class Config:
    env: EnvConfig = _node(EnvConfig)
    agent: AgentConfig = _node(AgentConfig)
    train: TrainConfig = _node(TrainConfig)
    checkpoint: CheckpointConfig = _node(CheckpointConfig)
    sweep: SweepConfig = _node(SweepConfig)
    wandb: WandbConfig = _node(WandbConfig)
    seed: int = 0  # base PRNG seed; vmapped seed i uses fold_in(PRNGKey(seed), i)
    run_name: str = ""  # free-form label stored with the run
    out_dir: str = "runs"  # where run directories go (hydra.run.dir in configs/config.yaml)
    tensorboard: bool = True  # write TensorBoard event files under <run dir>/tb
    # JAX's persistent compilation cache (agents.host.compile_cache): a rerun / resume / sweep job with
    # the same shapes reads its programs from here instead of compiling them again; null = off
    compile_cache: Optional[str] = "${oc.env:MJX_PUSH_COMPILE_CACHE,'~/.cache/mjx-push/jax'}"
    # a run directory to continue from its last checkpoint (with that run's settings), or auto: continue
    # the run already in this job's own directory (same settings only; for cluster requeues; needs a fixed
    # hydra.run.dir or a multirun job dir), else start one there. null refuses a directory holding a run.
    resume: Optional[str] = None

    def __post_init__(self):
        _need_int("seed", self.seed, 0)
        if self.seed > MAX_SEED:
            fail("seed", self.seed, f"it must be an integer in [0, {MAX_SEED}] (evaluation uses seed + 1000003 < 2**32)")
        if not isinstance(self.run_name, str):
            fail("run_name", self.run_name, "it must be a string")
        _need_bool("tensorboard", self.tensorboard)
        need = 2 * self.train.num_envs * self.env.episode_length
        if self.train.buffer_size < need:
            fail("train.buffer_size", self.train.buffer_size,
                 f"it must hold >= 2 episodes per env slot: >= 2 * num_envs * episode_length = {need}")
        _check_sweep(self.sweep, self.agent, self.train)


HOST_KEYS = ("out_dir", "tensorboard", "compile_cache", "resume", "wandb")  # how train.py runs, not what a run is
SECTIONS = {"env": EnvConfig, "agent": AgentConfig, "train": TrainConfig, "checkpoint": CheckpointConfig,
            "sweep": SweepConfig, "wandb": WandbConfig}


def _names(cls) -> List[str]:
    return [f.name for f in dataclasses.fields(cls)]


def _refuse_unknown(values: Mapping[str, Any], cls, section: str) -> None:
    names = _names(cls)
    for k in values:
        if k not in names:
            key = f"{section}.{k}" if section else k
            near = difflib.get_close_matches(k, names, n=2, cutoff=0.6)
            hint = f"did you mean {' or '.join((section + '.' if section else '') + n for n in near)}? " if near else ""
            where = f"the {section}.* keys are" if section else "the top-level keys are"
            fail(key, values[k], f"it is not a setting; {hint}{where} {sorted(names)}")


def _precheck_env(values: Mapping[str, Any]) -> None:
    """What EnvConfig's own checks leave to its caller, for every field by its type: a float that is
    inf/NaN, an integer given as a boolean."""
    hints = typing.get_type_hints(EnvConfig)
    for k, v in values.items():
        if hints.get(k) is float and isinstance(v, float) and not math.isfinite(v):
            fail(f"env.{k}", v, "it must be a finite number > 0")
        if hints.get(k) is int and isinstance(v, bool):
            fail(f"env.{k}", v, "it must be an integer >= 1")


def is_int_field(cls, name: str) -> bool:
    """Whether field ``name`` of config dataclass ``cls`` holds an integer (int or Optional[int])."""
    t = typing.get_type_hints(cls).get(name)
    return t is int or (typing.get_origin(t) is typing.Union and int in typing.get_args(t)
                        and float not in typing.get_args(t))


def _integral(values: Mapping[str, Any], cls) -> dict:
    """Integer fields given as integral floats (``train.buffer_size=1e6``, as YAML reads 1e6) become
    integers; anything else is left for the field's own check."""
    return {k: int(v) if is_int_field(cls, k) and isinstance(v, float) and math.isfinite(v) and v.is_integer()
            else v for k, v in values.items()}


def build(d: Mapping[str, Any]) -> Config:
    """The validated, frozen Config of a plain dict (Hydra's composed config, a stored config.json,
    a test's few keys); missing keys take their defaults."""
    if not isinstance(d, Mapping):
        fail("config", d, "it must be a mapping of settings")
    d = {k: v for k, v in d.items() if k != "hydra"}
    _refuse_unknown(d, Config, "")
    parts = {}
    for name, cls in SECTIONS.items():
        values = d.get(name) or {}
        if name == "sweep" and isinstance(values, (list, tuple)) and all(
                isinstance(p, (list, tuple)) and len(p) == 2 for p in values):
            values = dict(values)  # ((name, values), ...): how config.json stored a sweep before SweepConfig
        if not isinstance(values, Mapping):
            fail(name, values, f"it must be a mapping of {name}.* keys")
        _refuse_unknown(values, cls, name)
        values = _integral(values, cls)
        if name == "env":
            _precheck_env(values)
        parts[name] = cls(**values)
    top = {k: v for k, v in d.items() if k not in SECTIONS}
    if top.get("run_name") is None:
        top.pop("run_name", None)
    return Config(**parts, **top)


def run_dict(cfg: Config) -> dict:
    """The settings that make a run (config.json): everything but HOST_KEYS."""
    return {k: v for k, v in dataclasses.asdict(cfg).items() if k not in HOST_KEYS}


def _schema(cls, done: dict):
    """A non-frozen twin of a config dataclass for OmegaConf (which makes frozen ones read-only and
    tuples immutable): the same field names, types (tuples as lists) and defaults, nested twins."""
    if cls in done:
        return done[cls]
    hints = typing.get_type_hints(cls)
    fields = []
    for f in dataclasses.fields(cls):
        t = hints[f.name]
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        if dataclasses.is_dataclass(t):
            twin = _schema(t, done)
            fields.append((f.name, twin, dataclasses.field(default_factory=twin)))
            continue
        inner = [a for a in typing.get_args(t) if a is not type(None)]
        opt = type(None) in typing.get_args(t)
        tup = typing.get_origin(t) is tuple or (inner and typing.get_origin(inner[0]) is tuple)
        if tup:
            item = typing.get_args(t if typing.get_origin(t) is tuple else inner[0])[0]
            t = Optional[List[item]] if opt else List[item]
            fields.append((f.name, t, dataclasses.field(default_factory=lambda d=default: None if d is None else list(d))))
        else:
            fields.append((f.name, t, dataclasses.field(default=default)))
    done[cls] = dataclasses.make_dataclass(cls.__name__, fields)
    return done[cls]


def register() -> None:
    """Store the schema in Hydra's ConfigStore as ``schema`` (configs/config.yaml lists it first in
    its defaults). Idempotent."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="schema", node=_schema(Config, {}))
