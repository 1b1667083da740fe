"""The training loop: it learns a sparse goal task with HER (without HER: tests/test_sweep.py), compiles once,
vmaps seeds, and the entry point runs end to end."""

import json
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import jit_quick, train_py

from agents.algos import make_agent
from agents.config import build as build_config
from agents.host.program import seed_keys
from agents.host.runner import run
from agents.replay.loop import make_train
from mjx_push import make_env

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

POINT_ENV = dict(task="point", distance_threshold=0.1, episode_length=20, action_scale=0.15)
POINT_TRAIN = dict(num_envs=8, total_env_steps=6000, batch_size=128, buffer_size=20000, learning_starts=400,
                   updates_per_env_step=0.25, eval_every=800, eval_episodes=64)


def _point_cfg(algo, her_strategy="future", **train):
    return build_config({"env": POINT_ENV, "agent": dict(algo=algo, hidden_sizes=[64, 64]),
                         "train": {**POINT_TRAIN, "her_strategy": her_strategy, **train}, "tensorboard": False})


@pytest.mark.parametrize("algo", ["sac", "tqc"])
def test_learns_sparse_point_task_with_her(algo, tmp_path):
    summary = run(_point_cfg(algo), str(tmp_path))
    assert summary["final_eval_success_mean"] > 0.9, summary


def test_stop_at_success_ends_a_learned_run(tmp_path):
    """train.stop_at_success: the run ends, with a checkpoint, after stop_patience evaluations in a row at or
    above the threshold, long before total_env_steps; summary.json says why."""
    summary = run(_point_cfg("sac", total_env_steps=24000, stop_at_success=0.9, stop_patience=2), str(tmp_path))
    recs = [json.loads(line) for line in open(tmp_path / "metrics.jsonl")]
    assert summary["stopped_by"] == "stop_at_success" and not summary["complete"], summary
    assert summary["chunks"] == len(recs) < 30, summary  # 30 chunks of 800 env steps would be the whole run
    assert all(r["eval_success_mean"] >= 0.9 for r in recs[-2:])
    assert not (len(recs) > 2 and recs[-3]["eval_success_mean"] >= 0.9 and recs[-2]["eval_success_mean"] >= 0.9)
    assert os.path.isdir(tmp_path / "checkpoints" / str(summary["chunks"]))


def _tiny_trainer(algo="sac", **train):
    cfg = build_config({"env": POINT_ENV, "agent": dict(algo=algo, hidden_sizes=[8]),
                        "train": {**POINT_TRAIN, "eval_every": 16, "batch_size": 16, **train}})
    return make_train(cfg.train, make_env(cfg.env), make_agent(cfg.agent)), cfg


def test_chunk_compiles_once_and_key_advances():
    trainer, _ = _tiny_trainer()
    traces = []

    def counted(ts):
        traces.append(1)
        return trainer.train_chunk(ts)

    chunk = jit_quick(counted, donate_argnums=0)
    ts = jit_quick(trainer.prefill)(jit_quick(trainer.init)(jax.random.PRNGKey(0)))
    keys, steps = [], []
    for _ in range(3):
        keys.append(np.asarray(ts.key))
        ts, m = chunk(ts)
        steps.append(int(m["env_steps"]))
    assert len(traces) == 1
    assert len({k.tobytes() for k in keys}) == 3
    assert steps[1] - steps[0] == steps[2] - steps[1] == 16


def test_vmapped_seeds_equal_separate_runs_and_differ():
    trainer, _ = _tiny_trainer()

    def one(key):
        ts = trainer.prefill(trainer.init(key))
        ts, m = trainer.train_chunk(ts)
        return m["critic_loss"]

    keys = seed_keys(3, 2)
    vm = np.asarray(jit_quick(jax.vmap(one))(keys))
    single = np.array([jit_quick(one)(keys[i]) for i in range(2)])
    np.testing.assert_allclose(vm, single, rtol=1e-4, atol=1e-6)
    assert vm[0] != vm[1]


def test_updates_per_env_step_must_be_whole_per_vector_step():
    with pytest.raises(ValueError, match="train.updates_per_env_step"):
        _tiny_trainer(updates_per_env_step=0.3)


@pytest.mark.parametrize(
    "override, key",
    [
        ({"agent": {"algo": "ppo"}}, "agent.algo"),
        ({"train": {"batch_size": -1}}, "train.batch_size"),
        ({"train": {"buffer_size": 100, "batch_size": 512}}, "train.buffer_size"),
        ({"train": {"her_strategy": "later"}}, "train.her_strategy"),
        ({"train": {"num_envs": 0}}, "train.num_envs"),
        ({"env": {"reward_type": "shaped"}}, "env.reward_type"),
        ({"train": {"bogus": 1}}, "train.bogus"),
    ],
)
def test_bad_config_names_the_key(override, key):
    d = {"env": dict(POINT_ENV), "agent": {"algo": "sac"}, "train": dict(POINT_TRAIN)}
    for section, vals in override.items():
        d[section] = {**d[section], **vals}
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        build_config(d)


def test_train_py_rejects_bad_value_before_compiling(tmp_path):
    p = train_py("algo=sac", "train.batch_size=-1", f"out_dir={tmp_path}")
    assert p.returncode == 2, p.stderr
    assert "train.batch_size=-1" in p.stderr
    p = train_py("algo=ppo", f"out_dir={tmp_path}")
    assert p.returncode != 0 and "ppo" in p.stderr


def test_train_py_sweep_of_each_algo_writes_run_directories(point_smoke_sweep):
    """`python train.py -m algo=ddpg,sac,tqc` (a Hydra multirun: one process, three runs)."""
    p, tmp_path = point_smoke_sweep
    assert p.returncode == 0, p.stdout + p.stderr
    (sweep,) = os.listdir(os.path.join(tmp_path, "multirun"))
    sweep = os.path.join(tmp_path, "multirun", sweep)
    runs = sorted(d for d in os.listdir(sweep) if os.path.isdir(os.path.join(sweep, d)))
    assert [r.split("_")[1] for r in runs] == ["ddpg", "sac", "tqc"], runs
    for algo, r in zip(["ddpg", "sac", "tqc"], runs):
        run_dir = os.path.join(sweep, r)
        files = set(os.listdir(run_dir))
        assert {"config.json", "metrics.jsonl", "metrics.csv", "summary.json", "tb", ".hydra", "checkpoints"} <= files
        lines = [json.loads(l) for l in open(os.path.join(run_dir, "metrics.jsonl"))]
        assert len(lines) >= 2 and lines[-1]["env_steps"] >= 800
        assert json.load(open(os.path.join(run_dir, "summary.json")))["algo"] == algo
    assert p.stdout.count("env steps/s") >= 6


def test_train_py_push_cpu_smoke(tmp_path):
    """The main job on FrankaPush itself, with the CPU smoke preset; its compiled programs go to the
    persistent compilation cache given (the training chunk among them)."""
    cache = tmp_path / "xla_cache"
    p = train_py("algo=sac", "preset=cpu_smoke", f"out_dir={tmp_path / 'runs'}", f"compile_cache={cache}")
    assert p.returncode == 0, p.stdout + p.stderr
    assert any(f.startswith("jit_train_chunk") for f in os.listdir(cache)), os.listdir(cache)
    assert "Unable to initialize backend" not in p.stdout + p.stderr  # JAX's INFO lines stay out
    (run_dir,) = [os.path.join(tmp_path, "runs", d) for d in os.listdir(tmp_path / "runs")]
    summary = json.load(open(os.path.join(run_dir, "summary.json")))
    assert summary["task"] == "push" and summary["complete"] and summary["env_steps"] >= 800
    assert os.listdir(os.path.join(run_dir, "checkpoints"))


def test_matmul_precision_reaches_the_traced_update():
    """train.matmul_precision is applied while tracing: float32 marks every dot HIGHEST."""
    from agents.host.runner import matmul_precision

    trainer, cfg = _tiny_trainer()
    ts = jax.eval_shape(lambda k: trainer.prefill(trainer.init(k)), jax.random.PRNGKey(0))

    def lowered(name):
        with matmul_precision(name):
            return jax.jit(trainer.train_chunk).lower(ts).as_text()

    assert "HIGHEST" not in lowered("default")
    text = lowered("float32")
    assert text.count("dot_general") > 0 and "HIGHEST" in text


def test_cpu_programs_compile_at_their_optimisation_levels(monkeypatch):
    """On the CPU, init compiles at LLVM level 0 and the chunk at level 1 (agents.host.compile_options),
    prefill and evaluate at XLA's default; other platforms, and a level the user put into XLA_FLAGS, keep
    XLA's own. The program's jits carry the options into the runner's lower().compile()."""
    from agents.host.compile_options import OPTION as level, compiler_options
    from agents.host.program import build_program

    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_use_fusion_emitters=false")
    cfg = _point_cfg("ddpg", num_envs=4, eval_every=16, batch_size=16, buffer_size=800, learning_starts=16)
    p = build_program(cfg)
    shapes = p.state_shapes()
    lowered = {"init": p.init.lower(p.seed_keys()), "prefill": p.prefill.lower(shapes),
               "train_chunk": p.train_chunk.lower(shapes), "evaluate": p.evaluate.lower(shapes.agent, p.eval_keys(0))}
    kvs = {name: dict(low._lowering._compiler_options_kvs or ()) for name, low in lowered.items()}
    assert kvs == {"init": {level: 0}, "prefill": {}, "train_chunk": {level: 1}, "evaluate": {}}
    assert compiler_options("gpu", "train_chunk") is None and compiler_options("cuda", "init") is None
    monkeypatch.setenv("XLA_FLAGS", f"--xla_cpu_use_fusion_emitters=false --{level}=3")
    assert compiler_options("cpu", "init") is None and compiler_options("cpu", "train_chunk") is None


def test_a_run_directory_is_never_overwritten_and_resume_auto_continues_it(tmp_path):
    """A new run in a directory that holds one is refused (a cluster requeue or a reused
    hydra.run.dir must not overwrite it); resume=auto starts a fresh directory, continues one that
    holds a run with the same settings, and refuses other settings."""
    d = str(tmp_path / "run")
    base = ["env=point", "preset=cpu_smoke", f"hydra.run.dir={d}", "tensorboard=false"]
    p = train_py(*base, "resume=auto")  # nothing there yet: a new run
    assert p.returncode == 0, p.stdout + p.stderr
    assert "resumed" not in p.stdout and json.load(open(os.path.join(d, "summary.json")))["complete"]
    metrics = open(os.path.join(d, "metrics.jsonl")).read()
    ckpts = sorted(os.listdir(os.path.join(d, "checkpoints")))

    p = train_py(*base)  # a plain new run there: refused before anything is written
    assert p.returncode == 2, p.stdout + p.stderr
    assert "already holds a run" in p.stderr and f"resume={d}" in p.stderr
    p = train_py(*base, "resume=auto", "agent.actor_lr=0.01")  # other settings: refused, naming them
    assert p.returncode == 2, p.stdout + p.stderr
    assert "agent.actor_lr: stored 0.001, given 0.01" in p.stderr
    assert open(os.path.join(d, "metrics.jsonl")).read() == metrics
    assert sorted(os.listdir(os.path.join(d, "checkpoints"))) == ckpts

    p = train_py(*base, "resume=auto")  # same settings, a finished run: nothing to train, nothing compiled
    assert p.returncode == 0, p.stdout + p.stderr
    assert "is already complete; nothing to train" in p.stdout and "compil" not in p.stdout
    assert open(os.path.join(d, "metrics.jsonl")).read() == metrics

    # resume=<dir> with a setting that differs from the stored run is refused (it used to be
    # silently ignored); settings equal to the stored ones are fine. Hydra's own time-stamped
    # directory under out_dir is removed, since the run's records go to <dir>.
    out = str(tmp_path / "out")
    p = train_py(f"resume={d}", "train.total_env_steps=2000", f"out_dir={out}")
    assert p.returncode == 2, p.stdout + p.stderr
    assert "train.total_env_steps: stored 800, given 2000" in p.stderr and "drop them" in p.stderr
    p = train_py(f"resume={d}", "env=point", "train.total_env_steps=800", f"out_dir={out}")
    assert p.returncode == 0 and "already complete" in p.stdout, p.stdout + p.stderr
    assert not os.path.exists(out) or os.listdir(out) == [], os.listdir(out)
    assert open(os.path.join(d, "metrics.jsonl")).read() == metrics


def test_train_py_sweep_through_the_submitit_launcher(tmp_path):
    """The cluster path of README: `-m hydra/launcher=submitit_slurm resume=auto ...`, here through
    submitit's local launcher (the same plugin and job pickling, without a SLURM scheduler)."""
    p = train_py("-m", "hydra/launcher=submitit_local", "env=point", "preset=cpu_smoke", "seed=0,1",
                  "resume=auto", "tensorboard=false", f"out_dir={tmp_path}")
    assert p.returncode == 0, p.stdout + p.stderr
    (sweep,) = os.listdir(os.path.join(tmp_path, "multirun"))
    sweep = os.path.join(tmp_path, "multirun", sweep)
    runs = sorted(r for r in os.listdir(sweep) if r.endswith(("_s0", "_s1")))
    assert len(runs) == 2, os.listdir(sweep)
    for seed, r in enumerate(runs):
        summary = json.load(open(os.path.join(sweep, r, "summary.json")))
        assert summary["complete"] and summary["env_steps"] >= 800
        assert json.load(open(os.path.join(sweep, r, "config.json")))["seed"] == seed


@pytest.mark.parametrize("algo", ["ddpg", "sac", "tqc"])
def test_every_setting_is_in_the_composed_config_with_its_schema_default(algo):
    """configs/ composes onto the schema generated from agents/config.py, so every field (physics
    included) can be overridden without Hydra's `+` and has the dataclass's default unless a group
    file overrides it; the override check refuses an agent key the chosen algorithm ignores."""
    import dataclasses

    from hydra import compose, initialize_config_dir

    from agents.config import AgentConfig, agent_keys, register
    from agents.host.overrides import check
    from mjx_push import EnvConfig

    register()
    with initialize_config_dir(config_dir=os.path.join(ROOT, "configs"), version_base=None):
        cfg = compose("config", overrides=[f"algo={algo}", "agent.max_grad_norm=1.0", "env.n_substeps=5"])
    assert set(cfg.agent) == {f.name for f in dataclasses.fields(AgentConfig)}
    assert set(cfg.env) == {f.name for f in dataclasses.fields(EnvConfig)}
    for f in dataclasses.fields(AgentConfig):
        if f.name not in ("algo", "max_grad_norm"):
            assert cfg.agent[f.name] == (list(f.default) if isinstance(f.default, tuple) else f.default), f.name
    from agents.host.settings import from_hydra

    built = from_hydra(cfg)
    assert built.agent.max_grad_norm == 1.0 and built.env.n_substeps == 5 and built.agent.algo == algo
    ignored = sorted({f.name for f in dataclasses.fields(AgentConfig)} - set(agent_keys(algo)))
    for name in ignored:
        assert f"agent.{name} is read only by algo=" in check([f"algo={algo}", f"agent.{name}=1"], os.path.join(ROOT, "configs"))
    assert len(ignored) == {"ddpg": 9, "sac": 3, "tqc": 0}[algo]


@pytest.mark.parametrize("args,message", [
    (["train.num_env=4"], "train.num_env is not a setting; did you mean train.num_envs"),
    (["agent.actorlr=1"], "did you mean agent.actor_lr"),
    (["agent.n_quantiles=10"], "agent.n_quantiles is read only by algo=tqc, not by algo=sac"),
    (["-m", "algo=tqc,ddpg", "agent.alpha_lr=0.1"], "agent.alpha_lr is read only by algo=sac|tqc, not by algo=ddpg"),
    (["algo=ppo"], "algo='ppo' is not allowed; choose one of ['ddpg', 'sac', 'tqc']"),
    (["env=foo"], "env='foo' is not allowed; choose one of ['pick_and_place', 'point', 'push', 'slide']"),
    (["seeds=3"], "seeds is not a setting; did you mean seed"),
    (["train.batch_size=abc"], "train.batch_size='abc' is not allowed; it must be an integer"),
    (["env.timestep=fast"], "env.timestep='fast' is not allowed; it must be a number"),
    (["agent.hidden_sizes=256,256"], "agent.hidden_sizes='256,256' is not allowed; a list is written in brackets"),
])
def test_misspelled_overrides_are_named_before_hydra(args, message):
    from agents.host.overrides import check

    assert message in check(args, os.path.join(ROOT, "configs"))


@pytest.mark.parametrize("args", [
    ["algo=tqc", "agent.n_quantiles=10", "train.num_envs=8"], ["+agent.anything=1"], ["hydra.run.dir=x", "-m"],
    ["--cfg", "job", "env=slide", "agent.max_grad_norm=1"], ["algo=choice(sac,tqc)"], ["preset=gpu_fast", "seed=3"],
])
def test_valid_overrides_pass_the_check(args):
    from agents.host.overrides import check

    assert check(args, os.path.join(ROOT, "configs")) is None


def test_integral_floats_are_accepted_for_integer_settings():
    """train.buffer_size=1e6 (as the README writes Table 1) means 1000000; 1.5 stays for the check to refuse."""
    from agents.config import build
    from agents.host.overrides import check, integral_ints

    argv = ["train.buffer_size=1e6", "train.total_env_steps=2.5e5", "env.n_substeps=2e1", "train.batch_size=1.5",
            "agent.actor_lr=1e-3", "seed=3", "hydra.run.dir=x"]
    assert integral_ints(argv) == ["train.buffer_size=1000000", "train.total_env_steps=250000", "env.n_substeps=20",
                                   "train.batch_size=1.5", "agent.actor_lr=1e-3", "seed=3", "hydra.run.dir=x"]
    assert check(integral_ints(argv[:3]), os.path.join(ROOT, "configs")) is None
    assert "train.batch_size=1.5 is not allowed" in check(integral_ints(argv[3:4]), os.path.join(ROOT, "configs"))
    assert build({"train": {"buffer_size": 1e6}}).train.buffer_size == 1_000_000  # a YAML 1e6 too


def test_train_py_misspelled_key_exits_2_without_a_run_directory(tmp_path):
    p = train_py("train.num_env=4", f"out_dir={tmp_path}")
    assert p.returncode == 2 and "did you mean train.num_envs" in p.stderr, p.stdout + p.stderr
    p = train_py("train.batch_size=-1", f"out_dir={tmp_path}")  # a bad value, found after Hydra made the dir
    assert p.returncode == 2 and "train.batch_size" in p.stderr, p.stdout + p.stderr
    assert os.listdir(tmp_path) == []


def test_importing_the_env_prints_nothing():
    """mujoco.mjx prints "Failed to import warp" on every start where the optional Warp backend is
    missing; the package imports it quietly so a run's output starts with the run."""
    p = subprocess.run([sys.executable, "-c", "import mjx_push.push"], cwd=ROOT, capture_output=True, text=True,
                       env={**os.environ, "JAX_PLATFORMS": "cpu"}, timeout=120)
    assert p.returncode == 0 and p.stdout == "", p.stdout + p.stderr


def test_an_unusable_compile_cache_warns_and_is_left_off(tmp_path, capsys):
    from agents.host import compile_cache

    before = jax.config.jax_compilation_cache_dir
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert compile_cache.enable(str(blocker / "cache")) is None
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "compile_cache=" in err and "compiling without the cache" in err
    assert compile_cache.enable(None) is None and compile_cache.enable("") is None
    assert all(compile_cache.enable(v) is None for v in ("null", "None", "off"))  # MJX_PUSH_COMPILE_CACHE=null
    assert not os.path.exists("null")
    assert jax.config.jax_compilation_cache_dir == before  # the process's JAX settings were left alone


def test_a_second_process_is_refused_a_run_directory_in_use(tmp_path):
    """Two writers would interleave metrics.jsonl and mix checkpoints of two histories."""
    from agents.host import run_lock

    run_dir = tmp_path / "run"
    with run_lock.held(str(run_dir)):
        p = train_py("env=point", "preset=cpu_smoke", f"hydra.run.dir={run_dir}", "resume=auto")
    assert p.returncode == 2, p.stdout + p.stderr
    assert f"error: {run_dir} is in use: another process (pid {os.getpid()}) is training that run" in p.stderr
    assert not (run_dir / "config.json").exists()  # nothing of a run written (Hydra's own train.log aside)
    assert "run directory:" not in (run_dir / "train.log").read_text()
    with run_lock.held(str(run_dir)):  # released: the same process, or the next one, takes it again
        pass
