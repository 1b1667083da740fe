"""The training loop: it learns a sparse goal task with HER (without HER: tests/test_sweep.py), compiles once,
vmaps seeds, and the entry point runs end to end."""

import dataclasses
import json
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import POINT_ENV, POINT_TRAIN, ROOT, jit_quick, tiny_point_cfg, train_py

from agents.algos import make_agent
from agents.config import build as build_config
from agents.host.program import seed_keys
from agents.host.rundir.metrics import read_metrics
from agents.host.runner import run
from agents.replay import buffer as rb
from agents.replay import her
from agents.training.loop import make_train, make_update
from mjx_push import make_env


def _point_cfg(algo, her_strategy="future", **train):
    return build_config(
        {
            "env": POINT_ENV,
            "agent": dict(algo=algo, hidden_sizes=[64, 64]),
            "train": {**POINT_TRAIN, "her_strategy": her_strategy, **train},
            "tensorboard": False,
        }
    )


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
    # the stop was confirmed on train.stop_confirm_episodes (200) other episodes than the chunk's 64
    confirmation = summary["stop_confirmation"]
    assert (
        confirmation["held"] and confirmation["episodes"] == 200 and confirmation["env_steps"] == recs[-1]["env_steps"]
    )
    assert np.mean(confirmation["success"]) >= 0.9


def _confirm_returns(monkeypatch, share) -> None:
    """Every program the runner builds confirms a stop with success ``share`` for each seed."""
    import agents.host.runner as runner

    built = runner.build_program

    def with_confirm(cfg, env=None, devices=None):
        program = built(cfg, env, devices)
        return program._replace(confirm=lambda agent, keys: {"eval_success": jnp.full(keys.shape[0], share)})

    monkeypatch.setattr(runner, "build_program", with_confirm)


def test_a_stop_the_confirming_evaluation_does_not_hold_trains_on(tmp_path, monkeypatch, capsys):
    """Evaluations at the threshold whose confirming evaluation falls short do not end the run."""
    _confirm_returns(monkeypatch, jnp.float32(0.0))
    summary = run(
        _point_cfg("sac", total_env_steps=8000, stop_at_success=0.01, stop_patience=1), str(tmp_path), stream=sys.stdout
    )
    assert summary["complete"] and summary["stopped_by"] is None, summary
    assert summary["stop_confirmation"]["held"] is False
    assert "over 200 episodes per seed, below train.stop_at_success=0.01; training on" in capsys.readouterr().out


def test_a_stop_confirmed_exactly_at_the_threshold_holds(tmp_path, monkeypatch):
    """A confirming evaluation of 2 successes in 200 episodes per seed holds stop_at_success=0.01, though its
    float32 share is 0.00999999978: success is judged on whole episodes, not on a float's last bit."""
    share = jnp.mean((jnp.arange(200) < 2).astype(jnp.float32))
    assert float(share) < 0.01  # the share as the evaluation computes it
    _confirm_returns(monkeypatch, share)
    summary = run(_point_cfg("sac", total_env_steps=8000, stop_at_success=0.01, stop_patience=1), str(tmp_path))
    assert summary["stopped_by"] == "stop_at_success" and summary["stop_confirmation"]["held"], summary


def test_a_physics_overflow_stops_the_run_before_its_chunk_is_saved(tmp_path, monkeypatch):
    """A chunk in which the engine could not hold a step's contacts (physics_overflows > 0) is not saved: the run
    stops with one error that names the count, the engine and the last good checkpoint."""
    import agents.host.runner as runner

    wait = runner.Compiles.wait

    def overflowing_after_two(self, poll=lambda: None):
        compiled, calls = wait(self, poll), []

        def chunk(ts, *args):
            ts, m, ev = compiled.train_chunk(ts, *args)
            calls.append(1)
            return ts, {**m, "physics_overflows": m["physics_overflows"] + (3.0 if len(calls) > 2 else 0.0)}, ev

        return compiled._replace(train_chunk=chunk)

    monkeypatch.setattr(runner.Compiles, "wait", overflowing_after_two)
    cfg = build_config(
        {
            "env": POINT_ENV,
            "agent": dict(algo="sac", hidden_sizes=[64, 64]),
            "train": {**POINT_TRAIN, "total_env_steps": 4800},
            "checkpoint": {"every_chunks": 1},
            "tensorboard": False,
        }
    )
    with pytest.raises(RuntimeError, match=r"could not hold the contacts or constraint rows of 3 env steps at chunk 3"):
        run(cfg, str(tmp_path))
    assert sorted(int(n) for n in os.listdir(tmp_path / "checkpoints") if n.isdigit()) == [1, 2]
    assert len(read_metrics(str(tmp_path))) == 3  # the chunk is recorded, not saved


def _tiny_trainer(algo="sac", **train):
    cfg = build_config(
        {
            "env": POINT_ENV,
            "agent": dict(algo=algo, hidden_sizes=[8]),
            "train": {**POINT_TRAIN, "eval_every": 16, "batch_size": 16, **train},
        }
    )
    return make_train(cfg.train, make_env(cfg.env), make_agent(cfg.agent)), cfg


def test_chunk_compiles_once_and_key_advances():
    trainer, _ = _tiny_trainer()
    traces = []

    def counted(ts, eval_key, i):
        traces.append(1)
        return trainer.train_chunk(ts, eval_key, i)

    chunk = jit_quick(counted, donate_argnums=0)
    ts = jit_quick(trainer.prefill)(jit_quick(trainer.init)(jax.random.PRNGKey(0)))
    keys, steps = [], []
    for i in range(3):
        keys.append(np.asarray(ts.key))
        ts, m, ev = chunk(ts, jax.random.PRNGKey(9), np.int32(i))
        steps.append(int(m["env_steps"]))
        assert int(ev["eval_chunk"]) == i
    assert len(traces) == 1
    assert len({k.tobytes() for k in keys}) == 3
    assert steps[1] - steps[0] == steps[2] - steps[1] == 16


def test_vmapped_seeds_equal_separate_runs_and_differ():
    trainer, _ = _tiny_trainer()

    def one(key):
        ts = trainer.prefill(trainer.init(key))
        ts, m, _ = trainer.train_chunk(ts, key, 0)
        return m["critic_loss"]

    keys = seed_keys(3, 2)
    vm = np.asarray(jit_quick(jax.vmap(one))(keys))
    single = np.array([jit_quick(one)(keys[i]) for i in range(2)])
    np.testing.assert_allclose(vm, single, rtol=1e-4, atol=1e-6)
    assert vm[0] != vm[1]


@pytest.mark.parametrize("algo", ["sac", "ddpg"])
def test_batches_drawn_ahead_are_the_batches_drawn_step_by_step(algo):
    """make_update draws its HER batches ahead in one vmapped call: the same batches, bit for bit, as each
    gradient step drawing its own with its key, and the same agent after the steps to float rounding (XLA
    compiles the two programs' steps into other fusions)."""
    trainer, cfg = _tiny_trainer(algo)
    env, agent, c = make_env(cfg.env), make_agent(cfg.agent), cfg.train
    ts = jit_quick(trainer.prefill)(jit_quick(trainer.init)(jax.random.PRNGKey(2)))
    keys, cdf = jax.random.split(jax.random.PRNGKey(7), 4), rb.row_cdf(ts.buffer)

    def draw(k):
        return her.sample(ts.buffer, k, c.batch_size, env, c.her_strategy, ts.relabel_prob, cdf, c.her_terminal)[0]

    ahead = jit_quick(jax.vmap(draw))(keys)
    for i in range(len(keys)):
        for x, y in zip(jax.tree.leaves(ahead), jax.tree.leaves(jit_quick(draw)(keys[i]))):
            np.testing.assert_array_equal(np.asarray(x)[i], np.asarray(y))
    key, out = jax.random.PRNGKey(5), {}
    for a in (True, False):
        out[a] = jit_quick(make_update(c, env, agent, 6, ahead=a))(ts.agent, ts.buffer, key, ts.relabel_prob)
    for x, y in zip(jax.tree.leaves(out[True]), jax.tree.leaves(out[False]), strict=True):
        np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-5, atol=1e-7)
    before = jax.tree.leaves(ts.agent.critic_params)
    assert any(not np.array_equal(a, b) for a, b in zip(before, jax.tree.leaves(out[True][0].critic_params)))


_VOLATILE = {"wall_s", "env_steps_per_s"}


def _stable(d):
    return [{k: v for k, v in r.items() if k not in _VOLATILE} for r in read_metrics(d)]


def test_same_seed_bit_identical_on_cpu_and_seeds_differ(tmp_path):
    cfg = tiny_point_cfg(algo="sac")
    a, b, c = (str(tmp_path / n) for n in "abc")
    run(cfg, a)
    run(cfg, b)
    run(tiny_point_cfg(algo="sac", seed=1), c)
    ra, rb_, rc = _stable(a), _stable(b), _stable(c)
    assert len(ra) == 3 and ra == rb_  # every float compared exactly (JSON keeps full precision)
    assert [r["critic_loss"] for r in ra] != [r["critic_loss"] for r in rc]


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
    """The main job on FrankaPush itself, with the CPU smoke preset, on the CPU's engine (MuJoCo C). JAX
    does not cache programs with host callbacks, so no program with the env's physics reaches the
    persistent compilation cache given (init, without it, does where it compiles in over a second)."""
    cache = tmp_path / "xla_cache"
    p = train_py("algo=sac", "preset=cpu_smoke", f"out_dir={tmp_path / 'runs'}", f"compile_cache={cache}")
    assert p.returncode == 0, p.stdout + p.stderr
    assert "[sac] push (MuJoCo C physics): 1 seed(s) x 4 envs" in p.stdout, p.stdout
    assert os.path.isdir(cache) and not any(f.startswith("jit_train_chunk") for f in os.listdir(cache)), cache
    assert "Unable to initialize backend" not in p.stdout + p.stderr  # JAX's INFO lines stay out
    (run_dir,) = [os.path.join(tmp_path, "runs", d) for d in os.listdir(tmp_path / "runs")]
    summary = json.load(open(os.path.join(run_dir, "summary.json")))
    assert summary["task"] == "push" and summary["complete"] and summary["env_steps"] >= 800
    assert os.listdir(os.path.join(run_dir, "checkpoints"))


def test_matmul_precision_reaches_the_traced_update():
    """train.matmul_precision is applied while tracing: float32 marks every dot HIGHEST, bf16_f32 asks for bfloat16
    inputs with float32 accumulation."""
    from agents.host.compile import matmul_precision

    trainer, cfg = _tiny_trainer()
    ts = jax.eval_shape(lambda k: trainer.prefill(trainer.init(k)), jax.random.PRNGKey(0))

    def lowered(name):
        with matmul_precision(name):
            return jax.jit(trainer.train_chunk).lower(ts, jax.random.PRNGKey(0), 0).as_text()

    assert "HIGHEST" not in lowered("default")
    text = lowered("float32")
    assert text.count("dot_general") > 0 and "HIGHEST" in text
    text = lowered("bf16_f32")
    assert "lhs_precision_type = bf16, rhs_precision_type = bf16, accumulation_type = f32" in text


def test_cpu_programs_compile_at_their_optimisation_levels(monkeypatch):
    """On the CPU, init compiles at LLVM level 0 and the chunk at level 1 (agents.host.compile),
    prefill and evaluate at XLA's default; other platforms, and a level the user put into XLA_FLAGS, keep
    XLA's own. The program's jits carry the options into the runner's lower().compile()."""
    from agents.host.compile import OPTION as level
    from agents.host.compile import compiler_options
    from agents.host.program import build_program

    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_use_fusion_emitters=false")
    cfg = _point_cfg("ddpg", num_envs=4, eval_every=16, batch_size=16, buffer_size=800, learning_starts=16)
    p = build_program(cfg)
    shapes = p.state_shapes()
    lowered = {
        "init": p.init.lower(p.seed_keys()),
        "prefill": p.prefill.lower(shapes),
        "train_chunk": p.train_chunk.lower(shapes, p.eval_keys(0), np.int32(0)),
        "evaluate": p.evaluate.lower(shapes.agent, p.eval_keys(0)),
    }
    kvs = {name: dict(low._lowering._compiler_options_kvs or ()) for name, low in lowered.items()}
    assert kvs == {"init": {level: 0}, "prefill": {}, "train_chunk": {level: 1}, "evaluate": {}}
    assert compiler_options("gpu", "train_chunk") is None and compiler_options("cuda", "init") is None
    monkeypatch.setenv("XLA_FLAGS", f"--xla_cpu_use_fusion_emitters=false --{level}=3")
    assert compiler_options("cpu", "init") is None and compiler_options("cpu", "train_chunk") is None


def test_the_compiled_program_is_the_jitted_program_with_its_programs_compiled():
    """``Compiles(program).wait()`` is the same record as ``build_program``'s: init, prefill, train_chunk and drain
    compiled, every other field the jitted program's own; the compiled init makes the state of ``state_shapes``
    and ``state_template``."""
    from agents.host.compile import Compiles
    from agents.host.program import Program, build_program, state_template

    cfg = tiny_point_cfg(algo="ddpg", train={"evaluation": "overlap"})
    program = build_program(cfg)
    compiled = Compiles(program).wait()
    assert type(compiled) is Program and compiled._fields == program._fields
    built = ("init", "prefill", "train_chunk", "drain")
    assert all(isinstance(getattr(compiled, f), jax.stages.Compiled) for f in built)
    assert all(getattr(compiled, f) is getattr(program, f) for f in Program._fields if f not in built)
    ts = compiled.prefill(compiled.init(compiled.seed_keys()))
    made = [(x.shape, x.dtype) for x in jax.tree.leaves(ts)]
    for shapes in (program.state_shapes(), state_template(program.cfg)):
        assert jax.tree.structure(shapes) == jax.tree.structure(ts)
        assert [(s.shape, s.dtype) for s in jax.tree.leaves(shapes)] == made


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

    # resume=<dir> with a setting that differs from the stored run is refused; settings equal to
    # the stored ones are fine. Hydra's own time-stamped
    # directory under out_dir is removed, since the run's records go to <dir>.
    out = str(tmp_path / "out")
    p = train_py(f"resume={d}", "train.batch_size=16", f"out_dir={out}")
    assert p.returncode == 2, p.stdout + p.stderr
    assert "train.batch_size: stored 32, given 16" in p.stderr and "drop them" in p.stderr
    p = train_py(f"resume={d}", "train.total_env_steps=400", f"out_dir={out}")  # fewer: refused
    assert p.returncode == 2 and "fewer than the run's own 800" in p.stderr, p.stdout + p.stderr
    p = train_py(f"resume={d}", "env=point", "train.total_env_steps=800", f"out_dir={out}")
    assert p.returncode == 0 and "already complete" in p.stdout, p.stdout + p.stderr
    assert not os.path.exists(out) or os.listdir(out) == [], os.listdir(out)
    assert open(os.path.join(d, "metrics.jsonl")).read() == metrics
    p = train_py(f"resume={d}", "train.total_env_steps=1000", f"out_dir={out}")  # more: trains it on, a chunk
    assert p.returncode == 0 and "resumed" in p.stdout, p.stdout + p.stderr
    assert open(os.path.join(d, "metrics.jsonl")).read().startswith(metrics)
    assert json.load(open(os.path.join(d, "summary.json")))["env_steps"] == 1000
    assert json.load(open(os.path.join(d, "config.json")))["train"]["total_env_steps"] == 1000


def test_train_py_sweep_through_the_submitit_launcher(tmp_path):
    """The cluster path of README: `-m hydra/launcher=submitit_slurm resume=auto ...`, here through
    submitit's local launcher (the same plugin and job pickling, without a SLURM scheduler)."""
    p = train_py(
        "-m",
        "hydra/launcher=submitit_local",
        "env=point",
        "preset=cpu_smoke",
        "seed=0,1",
        "resume=auto",
        "tensorboard=false",
        f"out_dir={tmp_path}",
    )
    assert p.returncode == 0, p.stdout + p.stderr
    (sweep,) = os.listdir(os.path.join(tmp_path, "multirun"))
    sweep = os.path.join(tmp_path, "multirun", sweep)
    runs = sorted(r for r in os.listdir(sweep) if r.endswith(("_s0", "_s1")))
    assert len(runs) == 2, os.listdir(sweep)
    for seed, r in enumerate(runs):
        summary = json.load(open(os.path.join(sweep, r, "summary.json")))
        assert summary["complete"] and summary["env_steps"] >= 800
        assert json.load(open(os.path.join(sweep, r, "config.json")))["seed"] == seed


def test_importing_the_env_prints_nothing():
    """mujoco.mjx prints "Failed to import warp" on every start where the optional Warp backend is
    missing; the package imports it quietly so a run's output starts with the run."""
    p = subprocess.run(
        [sys.executable, "-c", "import mjx_push.tasks.push"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**os.environ, "JAX_PLATFORMS": "cpu"},
        timeout=120,
    )
    assert p.returncode == 0 and p.stdout == "", p.stdout + p.stderr


def test_an_unusable_compile_cache_warns_and_is_left_off(tmp_path, capsys):
    from agents.host import compile as compilation

    before = jax.config.jax_compilation_cache_dir
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert compilation.enable_cache(str(blocker / "cache")) is None
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "compile_cache=" in err and "compiling without the cache" in err
    assert compilation.enable_cache(None) is None and compilation.enable_cache("") is None
    assert all(compilation.enable_cache(v) is None for v in ("null", "None", "off"))  # MJX_PUSH_COMPILE_CACHE=null
    assert not os.path.exists("null")
    assert jax.config.jax_compilation_cache_dir == before  # the process's JAX settings were left alone


def test_a_second_process_is_refused_a_run_directory_in_use(tmp_path):
    """Two writers would interleave metrics.jsonl and mix checkpoints of two histories."""
    from agents.host.rundir import lock as run_lock

    run_dir = tmp_path / "run"
    with run_lock.held(str(run_dir)):
        p = train_py("env=point", "preset=cpu_smoke", f"hydra.run.dir={run_dir}", "resume=auto")
    assert p.returncode == 2, p.stdout + p.stderr
    assert f"error: {run_dir} is in use: another process (pid {os.getpid()}) is training that run" in p.stderr
    assert not (run_dir / "config.json").exists()  # nothing of a run written (Hydra's own train.log aside)
    assert "run directory:" not in (run_dir / "train.log").read_text()
    with run_lock.held(str(run_dir)):  # released: the same process, or the next one, takes it again
        pass


def test_sampled_metrics_leave_the_gradient_steps_as_they_are():
    """make_update's ``sampled`` metrics (each group of update_unroll steps reports its last step's) take the same
    gradient steps as ``all`` (every step's), with or without a short last group, to float rounding (without the
    metrics' ops XLA may fuse a step otherwise: a last bit here and there, as another unroll does); with one step
    per group they are the same metrics, and with one group of six they are the last step's, not the mean."""
    trainer, cfg = _tiny_trainer()
    env, agent = make_env(cfg.env), make_agent(cfg.agent)
    ts = jit_quick(trainer.prefill)(jit_quick(trainer.init)(jax.random.PRNGKey(2)))
    key = jax.random.PRNGKey(5)

    def run(unroll, metrics):
        c = dataclasses.replace(cfg.train, update_unroll=unroll)
        return jit_quick(make_update(c, env, agent, 6, metrics=metrics))(ts.agent, ts.buffer, key, ts.relabel_prob)

    runs = {(u, m): run(u, m) for u in (1, 4, 6) for m in ("sampled", "all")}
    for u in (1, 4, 6):
        for x, y, z in zip(*(jax.tree.leaves(runs[k][0]) for k in ((u, "sampled"), (u, "all"), (1, "all")))):
            np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-5, atol=1e-7, err_msg=f"unroll={u}")
            np.testing.assert_allclose(np.asarray(x), np.asarray(z), rtol=1e-5, atol=1e-7)  # other fusions
    for k, v in runs[1, "all"][1].items():
        np.testing.assert_array_equal(np.asarray(runs[1, "sampled"][1][k]), np.asarray(v), err_msg=k)
        np.testing.assert_allclose(np.asarray(runs[4, "all"][1][k]), np.asarray(v), rtol=1e-6, err_msg=k)
    last, mean = runs[6, "sampled"][1]["critic_loss"], runs[6, "all"][1]["critic_loss"]
    assert np.isfinite(last) and float(last) != float(mean)
    with pytest.raises(ValueError, match="metrics='every'"):
        make_update(cfg.train, env, agent, 6, metrics="every")
