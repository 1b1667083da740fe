"""Data parallelism over 4 fake CPU devices (XLA_FLAGS=--xla_force_host_platform_device_count=4),
in a subprocess because the device count must be set before JAX starts."""

import os
import subprocess
import sys
import textwrap

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

SCRIPT = textwrap.dedent(
    """
    import dataclasses, os
    os.environ["XLA_FLAGS"] = os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=4"
    import jax, jax.numpy as jnp, numpy as np
    from agents.host import compile as compilation
    compilation.enable_cache(os.environ.get("MJX_PUSH_COMPILE_CACHE"))  # the session's: the resume below reads it
    from jax.sharding import Mesh, PartitionSpec as P
    from agents.algos import Spec, Transition, make_agent
    from agents.algos.common import get_hparams
    from agents.config import AgentConfig, build as build_config
    from agents.host.program import build_program, seed_keys, state_template
    from agents.training.loop import make_train
    from agents.training.parallel import AXIS
    from mjx_push import make_env
    assert len(jax.devices()) == 4
    from agents.host.compile import OPTION
    Q = {OPTION: 0}  # the script's own programs (conftest.QUICK_COMPILE)

    # 1. one DDPG update on a global batch split over 4 devices == the same update on one device
    cfg = AgentConfig(algo="ddpg", hidden_sizes=(16, 16))
    spec = Spec(6, 2)
    one, dp = make_agent(cfg), make_agent(cfg, axis_name=AXIS)
    state = one.init(jax.random.PRNGKey(0), spec)
    ks = jax.random.split(jax.random.PRNGKey(1), 4)
    B = 64
    batch = Transition(obs=jax.random.normal(ks[0], (B, 6)), action=jnp.tanh(jax.random.normal(ks[1], (B, 2))),
                       reward=-jnp.ones((B,)), next_obs=jax.random.normal(ks[2], (B, 6)),
                       discount=(jax.random.uniform(ks[3], (B,)) > 0.2).astype(jnp.float32))
    ref = state
    for _ in range(3):
        ref, _ = one.update(ref, batch, jax.random.PRNGKey(2))
    mesh = Mesh(jax.devices(), (AXIS,))
    def three(s, b):
        for _ in range(3):
            s, _ = dp.update(s, b, jax.random.PRNGKey(2))
        return s
    f = jax.jit(jax.shard_map(three, mesh=mesh, in_specs=(P(), P(AXIS)), out_specs=P(), check_vma=False),
                compiler_options=Q)
    got = f(state, batch)
    for a, b in zip(jax.tree.leaves(ref), jax.tree.leaves(got)):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=2e-5, atol=1e-6)
    print("update-equivalence ok")

    # 2. full data-parallel training (SAC, 2 vmapped seeds x 4 devices): parameters stay identical
    #    on every device, seeds differ, and step accounting equals the one-device run's
    rc_dict = {"env": dict(task="point", distance_threshold=0.1, episode_length=20, action_scale=0.15),
        "agent": dict(algo="sac", hidden_sizes=[16]),
        "train": dict(num_envs=8, num_seeds=2, total_env_steps=400, batch_size=32, buffer_size=1600,
                      learning_starts=80, eval_every=64, eval_episodes=8), "tensorboard": False}
    rc = build_config(rc_dict)
    env = make_env(rc.env)
    # the runner's programs (section 3 runs them again, from the compilation cache)
    rc4 = dataclasses.replace(rc, train=dataclasses.replace(rc.train, num_devices=4, total_env_steps=160 + 3 * 64))
    program = build_program(rc4)
    # the template a checkpoint is restored into (off these devices too): the shapes of the program's own state
    template, shapes = state_template(program.cfg), program.state_shapes()
    assert [(t.shape, t.dtype) for t in jax.tree.leaves(template)] == [
        (s.shape, s.dtype) for s in jax.tree.leaves(shapes)]
    assert shapes.env.obs["observation"].shape[:2] == (4, 2) and shapes.env.obs["observation"].sharding.spec == P(AXIS)
    ts = program.prefill(program.init(program.seed_keys()))
    for i in range(2):
        ts, m, ev = program.train_chunk(ts, program.eval_keys(i), np.int32(i))  # metrics combined over the devices
        assert ev["eval_success"].shape == (2,) and np.asarray(ev["eval_chunk"]).tolist() == [i, i]
    single = make_train(rc.train, env, make_agent(rc.agent))
    s0 = jax.jit(jax.vmap(single.init), compiler_options=Q)(seed_keys(0, 2))
    s1 = jax.jit(jax.vmap(single.prefill), compiler_options=Q)(s0)
    single_chunk = jax.jit(jax.vmap(single.train_chunk, in_axes=(0, 0, None)), compiler_options=Q)
    for i in range(2):
        s1, m1, _ = single_chunk(s1, seed_keys(9, 2), i)
    assert np.array_equal(np.asarray(m["env_steps"]), np.asarray(m1["env_steps"])), (m["env_steps"], m1["env_steps"])
    assert np.array_equal(np.asarray(m["grad_steps"]), np.asarray(m1["grad_steps"]))
    leaves = jax.tree.leaves((ts.agent.actor_params, ts.agent.critic_params, ts.agent.normalizer, ts.agent.log_alpha))
    assert all(bool(jnp.all(l == l[0:1])) for l in leaves), "parameters diverged across devices"
    assert not bool(jnp.all(leaves[0][:, 0] == leaves[0][:, 1])), "seeds should differ"
    assert ts.env.obs["observation"].sharding.spec == P(AXIS)
    ev = program.evaluate(ts.agent, seed_keys(5, 2))  # each device its share, combined
    assert ev["eval_success"].shape == (2,) and ev["eval_final_distance"].shape == (2,), ev
    # swept values come out of the program's init sharded over the devices like every other leaf
    rcs = dataclasses.replace(build_config({**dict(rc_dict), "sweep": {"critic_lr": [1e-3, 5e-4]}}),
                              train=dataclasses.replace(rc.train, num_devices=4))
    program = build_program(rcs)
    lr = get_hparams(program.init(program.seed_keys()).agent)["critic_lr"]
    assert lr.shape == (4, 2) and lr.sharding.spec == P(AXIS), lr.sharding
    assert np.allclose(np.asarray(lr), [[1e-3, 5e-4]] * 4)
    print("parallel-training ok")

    # 3. the runner with train.num_devices=4: runs, checkpoints sharded state, resumes
    import tempfile
    from agents.host.runner import run
    d = tempfile.mkdtemp()
    first = run(rc4, d, stop_after_chunks=2)
    assert first["chunks"] == 2 and first["env_steps"] == 160 + 2 * 64, first
    done = run(rc4, d, resume=True)
    assert done["complete"] and done["chunks"] == 3 and done["env_steps"] == 160 + 3 * 64, done
    assert len(done["final_eval_success"]) == 2
    print("RUN_DIR=" + d)
    try:
        run(dataclasses.replace(rc, train=dataclasses.replace(rc.train, num_devices=3)), d)
        raise AssertionError("8 envs over 3 devices must be refused")
    except ValueError as e:
        assert "train.num_envs=8" in str(e), e
    print("parallel-runner ok")
    """
)


def test_data_parallel_on_four_fake_devices():
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    p = subprocess.run([sys.executable, "-c", SCRIPT], cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stdout + p.stderr[-4000:]
    assert "update-equivalence ok" in p.stdout and "parallel-training ok" in p.stdout
    assert "parallel-runner ok" in p.stdout
    # the 4-device run's checkpoint loads and evaluates here, on one device
    from agents.tools.evaluate import evaluate_run

    (run_dir,) = [l.split("=", 1)[1] for l in p.stdout.splitlines() if l.startswith("RUN_DIR=")]
    out = evaluate_run(run_dir, episodes=4)
    assert len(out["success"]) == 2 and out["env_steps"] == 160 + 3 * 64, out


def test_per_device_config_rejects_indivisible_settings():
    import pytest

    from agents.config import TrainConfig
    from agents.training.parallel import per_device

    with pytest.raises(ValueError, match="train.num_envs=6"):
        per_device(TrainConfig(num_envs=6), 4)
    lc = per_device(TrainConfig(num_envs=16, batch_size=512, updates_per_env_step=1.0), 4)
    assert (lc.num_envs, lc.batch_size, lc.updates_per_env_step) == (4, 128, 4.0)
