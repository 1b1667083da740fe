"""Every setting of a run: frozen dataclasses (``fieldcheck``) whose fields declare type, default, allowed values
and help once, and their relations. A field's extra declarations: ``algos``, the algorithms that read it (default
all); ``sweep``, the ``Traced`` form per-seed values of it take (``sweep.<name>``); ``host``, a setting of the
process, not of the run (not in config.json). Other values derived from settings are functions of their readers."""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, List, Mapping, NamedTuple, Optional, Tuple

import fieldcheck as fc
from fieldcheck import message, setting
from mjx_push.config import EnvConfig

ALGOS = ("ddpg", "sac", "tqc")
SAC_TQC = ("sac", "tqc")
HER_STRATEGIES = ("future", "final", "episode", "none")
HER_TERMINALS = ("relabeled", "stored")
MAX_SEED = 2**32 - 1 - 1_000_003  # evaluation keys use seed + 1000003, and PRNGKey(seed) wraps at 2**32


class Traced(NamedTuple):
    """Where a sweepable setting's per-seed values go in the vmapped TrainState: its field ``into`` ("agent": the
    agent's state, under the setting's name) holds ``convert(value)`` of each seed's value, as f32."""

    into: str
    convert: Callable = lambda v: v


AGENT = Traced("agent")


def relabel_prob(n_sampled_goal):
    """HER's relabel probability for k sampled goals per real transition: k / (k + 1)."""
    return n_sampled_goal / (n_sampled_goal + 1.0)


def readers(f: dataclasses.Field) -> tuple:
    return f.metadata.get("algos") or ALGOS


@dataclasses.dataclass(frozen=True)
class AgentConfig(fc.Section):
    algo: str = setting("ddpg", "the algorithm (configs/algo/ picks it)", choices=ALGOS)
    hidden_sizes: Tuple[int, ...] = setting((256, 256, 256), "units per hidden layer, actor and critic (ReLU)", ge=1)
    actor_lr: float = setting(1e-3, "Adam learning rate of the actor", gt=0, sweep=AGENT)
    critic_lr: float = setting(1e-3, "Adam learning rate of the critic(s)", gt=0, sweep=AGENT)
    alpha_lr: float = setting(
        1e-3, "Adam learning rate of log(alpha), the entropy coefficient", gt=0, algos=SAC_TQC, sweep=AGENT
    )
    gamma: float = setting(0.95, "discount factor per env step", ge=0.0, le=1.0, sweep=AGENT)
    tau: float = setting(
        0.05, "Polyak step size: target <- tau * online + (1 - tau) * target", gt=0.0, le=1.0, sweep=AGENT
    )
    exploration_noise: Optional[float] = setting(
        None, "Gaussian action noise std; null: DDPG 0.2, SAC/TQC 0", ge=0, sweep=AGENT
    )
    target_entropy: Optional[float] = setting(None, "target entropy, nats; null = -action_size", algos=SAC_TQC)
    init_alpha: float = setting(1.0, "initial entropy coefficient alpha", gt=0, algos=SAC_TQC)
    n_critics: int = setting(2, "critics in the ensemble (DDPG has 1)", ge=1, algos=SAC_TQC)
    n_quantiles: int = setting(25, "quantiles per critic, M", ge=1, algos=("tqc",))
    top_quantiles_to_drop: int = setting(2, "target atoms dropped per critic", ge=0, algos=("tqc",))
    huber_kappa: float = setting(1.0, "quantile Huber threshold kappa, return units", gt=0, algos=("tqc",))
    normalize_obs: bool = setting(True, "normalise agent inputs with running mean and std")
    obs_clip: float = setting(200.0, "raw inputs clipped to +-obs_clip before statistics and normalisation", gt=0)
    norm_clip: float = setting(5.0, "normalised inputs clipped to +-norm_clip, std units", gt=0)
    norm_eps: float = setting(0.01, "floor on the running std, input units", gt=0)
    max_grad_norm: Optional[float] = setting(None, "global-norm gradient clip per optimizer; null = off", gt=0)
    policy_delay: int = setting(1, "critic updates per actor (and alpha) update", ge=1)
    update: str = setting(
        "fused",
        "fused: critic, actor and alpha losses of the step's starting parameters in one backward pass (Brax's SAC "
        "order) | sequential: the actor's loss against the critic this step updated (SB3's order, the report's)",
        choices=("fused", "sequential"),
    )
    log_std_min: float = setting(-20.0, "lower clip of the actor's log std", algos=SAC_TQC)
    log_std_max: float = setting(2.0, "upper clip of the actor's log std", algos=SAC_TQC)

    def _relations(self):
        n, drop, lo, hi = self.n_quantiles, self.top_quantiles_to_drop, self.log_std_min, self.log_std_max
        drop_ok = f"it must be an integer in [0, n_quantiles - 1] = [0, {n - 1}]"
        yield drop < n, message("agent.top_quantiles_to_drop", drop, drop_ok)
        yield hi > lo, message("agent.log_std_max", hi, f"it must be a finite number > log_std_min={lo}")


@dataclasses.dataclass(frozen=True)
class TrainConfig(fc.Section):
    num_envs: int = setting(64, "environments stepped in parallel per seed", ge=1)
    num_seeds: int = setting(1, "independent agents trained by one program (vmapped)", ge=1)
    total_env_steps: int = setting(500_000, "env transitions per seed (Table 1: 5e5)", ge=1)
    batch_size: int = setting(512, "transitions per gradient step (Table 1)", ge=1)
    buffer_size: int = setting(1_000_000, "replay capacity per seed, transitions (Table 1: 1e6)", ge=1)
    learning_starts: int = setting(1000, "random-action transitions collected before learning", ge=0)
    updates_per_env_step: float = setting(1.0, "gradient steps per env transition (Table 1: 1)", gt=0)
    eval_every: int = setting(2000, "env steps per seed between evaluations: one compiled chunk (Table 1)", ge=1)
    eval_episodes: int = setting(100, "deterministic episodes per evaluation", ge=1)
    evaluation: str = setting(
        "auto",
        "overlap: the evaluation's episodes ride in the next chunks' physics batch, reported when they end | "
        "after: they run after the chunk | auto: overlap on an accelerator, after on the CPU",
        choices=("auto", "overlap", "after"),
    )
    her_strategy: str = setting("future", "where HER takes the goals it relabels with", choices=HER_STRATEGIES)
    n_sampled_goal: int = setting(
        4,
        "HER relabels per real transition, k (relabel probability k / (k + 1)); 0: no HER",
        ge=0,
        sweep=Traced("relabel_prob", relabel_prob),
    )
    stop_at_success: Optional[float] = setting(None, "end the run at this eval success; null: never", gt=0.0, le=1.0)
    stop_patience: int = setting(3, "evaluations in a row at or above stop_at_success that end it", ge=1)
    stop_confirm_episodes: int = setting(
        200,
        "episodes of the evaluation of the stopping policy that must confirm a stop_at_success stop (after: "
        "run only where more than eval_episodes, 0: none; overlap, whose evaluations are of earlier chunks: always, "
        "with at least eval_episodes)",
        ge=0,
    )
    her_terminal: str = setting(
        "relabeled", "terminal where a sample reaches its goal | its episode ended (SB3 2.2.1)", choices=HER_TERMINALS
    )
    num_devices: int = setting(1, "devices to train data-parallel over; 0 = all local devices", ge=0)
    update_unroll: int = setting(1, "gradient steps per iteration of the compiled update loop (speed only)", ge=1)
    matmul_precision: str = setting(
        "default",
        "float32 matmuls: default (TF32 on an NVIDIA GPU) | bf16_f32 (bfloat16 inputs, float32 accumulation) | "
        "tensorfloat32 | float32 (full precision); on the CPU every choice computes float32 products",
        choices=("default", "bf16_f32", "tensorfloat32", "float32"),
    )

    def _relations(self):
        u, n, b = self.updates_per_env_step, self.num_envs, self.batch_size
        whole = f"updates_per_env_step * num_envs ({u * n:g}) must be a whole number >= 1 (gradient steps after "
        whole += f"each step of the {n} envs)"
        yield abs(u * n - round(u * n)) <= 1e-6 and round(u * n) >= 1, message("train.updates_per_env_step", u, whole)
        each = f"it must be >= train.num_envs ({n}): a chunk steps every env once or more"
        yield self.eval_every >= n, message("train.eval_every", self.eval_every, each)
        yield (
            self.buffer_size >= b,
            message("train.buffer_size", self.buffer_size, f"it must be >= train.batch_size ({b})"),
        )


@dataclasses.dataclass(frozen=True)
class CheckpointConfig(fc.Section):
    every_chunks: int = setting(10, "save after every N chunks and at the end; 0 = only at the end", ge=0)
    keep: int = setting(3, "checkpoints kept, oldest deleted", ge=1)
    save_buffer: bool = setting(True, "include the replay buffer and env states (an exact resume; larger files)")


def _sweep_config(*sections):
    """Per-seed values of the settings read from the state (one program's vmapped seeds differ in them): a field
    for each field declared with ``sweep``, of its name, each value checked as that field (``each``)."""
    out = []
    for hints, fields in map(fc.declared, sections):
        for n, m in ((n, f.metadata) for n, f in fields.items() if f.metadata.get("sweep")):
            help = f"{m['help']}; one value per seed (train.num_seeds of them); null = not swept"
            meta = dict(algos=m.get("algos"), sweep=m["sweep"], each=(fc.base_type(hints[n]), m))
            out.append((n, Optional[Tuple[float, ...]], setting(None, help, **meta)))
    ns = {"__module__": __name__}
    return dataclasses.make_dataclass("SweepConfig", out, bases=(fc.Section,), frozen=True, namespace=ns)


SweepConfig = _sweep_config(TrainConfig, AgentConfig)


@dataclasses.dataclass(frozen=True)
class WandbConfig(fc.Section):
    enabled: bool = setting(False, "log to Weights & Biases too (needs `pip install wandb`)")
    mode: str = setting(
        "offline", "offline: files under <run dir>/wandb, `wandb sync` later", choices=("offline", "online", "disabled")
    )
    project: str = setting("mjx-push", "W&B project name")


@dataclasses.dataclass(frozen=True)
class Config(fc.Section):
    env: EnvConfig = setting(EnvConfig, "the task and its physics (mjx_push.EnvConfig checks its own)")
    agent: AgentConfig = setting(AgentConfig, "networks, optimizers, losses (agents.algos)")
    train: TrainConfig = setting(TrainConfig, "envs, seeds, replay, HER, chunks, evaluation (agents.training.loop)")
    checkpoint: CheckpointConfig = setting(CheckpointConfig, "what and how often the runner saves")
    sweep: SweepConfig = setting(SweepConfig, "per-seed values of traced hyperparameters")
    wandb: WandbConfig = setting(WandbConfig, "Weights & Biases logging", host=True)
    seed: int = setting(0, "base PRNG seed; vmapped seed i uses fold_in(PRNGKey(seed), i)", ge=0, le=MAX_SEED)
    run_name: str = setting("", "a free-form label stored with the run")
    out_dir: str = setting("runs", "where run directories go (hydra.run.dir, configs/config.yaml)", host=True)
    tensorboard: bool = setting(True, "write TensorBoard events under <run dir>/tb", host=True)
    compile_cache: Optional[str] = setting(
        "${oc.env:MJX_PUSH_COMPILE_CACHE,'~/.cache/mjx-push/jax'}",
        "JAX's persistent compilation cache; null = off",
        host=True,
    )
    resume: Optional[str] = setting(None, "a run directory to continue, or auto: this job's own (train.py)", host=True)

    def _relations(self):
        t, algo, need = self.train, self.agent.algo, 2 * self.train.num_envs * self.env.episode_length
        slots = f"it must hold >= 2 episodes per env slot: >= 2 * num_envs * episode_length = {need}"
        yield t.buffer_size >= need, message("train.buffer_size", t.buffer_size, slots)
        for name, section in (("agent", self.agent), ("sweep", self.sweep)):
            for f in dataclasses.fields(section):
                yield (
                    algo in readers(f) or getattr(section, f.name) == f.default,
                    f"{name}.{f.name} is read only by algo={'|'.join(readers(f))}, not by algo={algo}",
                )
        each = {f.name: f.metadata["each"] for f in dataclasses.fields(self.sweep)}
        for name, values in swept(self.sweep):
            per_seed = f"it must have one value per seed: {t.num_seeds} (train.num_seeds), not {len(values)}"
            yield len(values) == t.num_seeds, message(f"sweep.{name}", values, per_seed)
            for i, v in enumerate(values):
                fc.value(f"sweep.{name}[{i}]", *each[name], v)
        no_her = "train.her_strategy is 'none', so no seed relabels: use future"
        n = self.sweep.n_sampled_goal
        yield n is None or t.her_strategy != "none", message("sweep.n_sampled_goal", n, no_her)


HOST_KEYS = tuple(f.name for f in dataclasses.fields(Config) if f.metadata.get("host"))


def build(d: Mapping[str, Any]) -> Config:
    """The validated, frozen Config of a plain dict (Hydra's composition, a run's config.json, a test's few keys);
    keys left out take their defaults."""
    return fc.make(Config, d)


def traced(name: str, values) -> Tuple[str, tuple]:
    """(where ``sweep.<name>``'s per-seed values go in the vmapped TrainState, those values in the form it holds)."""
    into, convert = fc.declared(SweepConfig)[1][name].metadata["sweep"]
    return into, tuple(convert(float(v)) for v in values)


def run_dict(cfg: Config) -> dict:
    """The settings that make a run (config.json): all but the host ones."""
    return {k: v for k, v in dataclasses.asdict(cfg).items() if k not in HOST_KEYS}


def swept(s: SweepConfig) -> Tuple[Tuple[str, Tuple[float, ...]], ...]:
    """((name, per-seed values), ...) of the swept names, sorted by name."""
    return tuple(sorted((f.name, getattr(s, f.name)) for f in dataclasses.fields(s) if getattr(s, f.name) is not None))


def sweep_groups(s: SweepConfig, num_seeds: int) -> List[Tuple[str, List[int]]]:
    """Seeds with the same swept values: [(label like 'n_sampled_goal=0', [seed indices])], in order."""
    pairs, out = swept(s), {}
    for i in range(num_seeds):
        out.setdefault(",".join(f"{name}={vals[i]:g}" for name, vals in pairs) or "all", []).append(i)
    return list(out.items())
