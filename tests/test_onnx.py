"""Policies as ONNX files (agents.host.policy.onnx) and the tools that take either policy format."""

import os

import jax
import numpy as np
import pytest

from agents.algos import Spec, make_agent
from agents.algos import normalizer as norm
from agents.config import AgentConfig
from agents.config import build as build_config
from agents.errors import UsageError
from agents.host.policy import (
    check_policy_env,
    checkpoint_policy,
    deterministic_policy,
    export_onnx_policy,
    export_policy,
    load_policy,
    read_policy,
)
from agents.host.rundir.config import write_run_config
from agents.host.runner import run
from agents.tools import (
    cli,
    evaluate,
    export,
)
from mjx_push import EnvConfig, make_env

ort = pytest.importorskip("onnxruntime")
pytest.importorskip("jax2onnx")

# The point-task run of tests/test_tools.py, so that its programs come from the session's compilation cache.
POINT_RUN = {
    "env": dict(task="point", distance_threshold=0.1, episode_length=20, action_scale=0.15),
    "agent": dict(algo="sac", hidden_sizes=[16]),
    "train": dict(
        num_envs=4,
        num_seeds=2,
        total_env_steps=160,
        batch_size=16,
        buffer_size=400,
        learning_starts=80,
        eval_every=40,
        eval_episodes=4,
    ),
    "tensorboard": False,
}
PUSH = EnvConfig(task="push")


def _agent_state(algo: str, spec: Spec, seed: int = 0, hidden=(256, 256, 256)):
    """An actor with random weights (numpy, scaled as a fresh init) and input statistics far from (0, 1), so
    normalisation matters. The rest of the agent state only has its structure (``jax.eval_shape``):
    exporting never reads it. Nothing here compiles."""
    cfg = AgentConfig(algo=algo, hidden_sizes=hidden)
    template = jax.eval_shape(lambda k: make_agent(cfg).init(k, spec), jax.random.PRNGKey(seed))
    rng = np.random.default_rng(seed)
    weight = lambda s: (
        rng.normal(size=s.shape) / np.sqrt(s.shape[0])
        if len(s.shape) == 2  # noqa: E731
        else 0.1 * rng.normal(size=s.shape)
    ).astype(np.float32)
    return cfg, template.replace(
        actor_params=jax.tree.map(weight, template.actor_params),
        normalizer=norm.NormalizerState(
            mean=rng.uniform(0.2, 0.8, spec.obs_size).astype(np.float32),
            var=rng.uniform(0.05, 0.2, spec.obs_size).astype(np.float32),
            count=np.float32(256),
        ),
        hparams=jax.tree.map(lambda x: np.zeros(x.shape, x.dtype), template.hparams),
    )


def _obs(spec: Spec, n: int = 100, seed: int = 2) -> np.ndarray:
    """Observations around the statistics, some past the normaliser's clip."""
    return np.asarray(jax.random.normal(jax.random.PRNGKey(seed), (n, spec.obs_size)) * 1.5 + 0.5, np.float32)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Every policy file the tests read, exported in one place: jax2onnx imports its plugins on a process's
    first conversion (about 11 s on the 2-core CPU), so a worker pays that once."""
    d = tmp_path_factory.mktemp("policies")
    out = {"dir": d}
    for algo in ("sac", "ddpg"):
        cfg, state = _agent_state(algo, Spec(21, 3))
        export_policy(state, cfg, str(d / f"{algo}.msgpack"), env_cfg=PUSH)
        export_onnx_policy(state, cfg, str(d / f"{algo}.onnx"), env_cfg=PUSH)
        out[algo] = (cfg, state)
    cfg, a = _agent_state("tqc", Spec(21, 3), seed=0, hidden=(32, 32))
    _, b = _agent_state("tqc", Spec(21, 3), seed=5, hidden=(32, 32))
    stack = lambda x, y: jax.tree.map(lambda u, v: np.stack([u, v]), x, y)  # noqa: E731
    two = a.replace(actor_params=stack(a.actor_params, b.actor_params), normalizer=stack(a.normalizer, b.normalizer))
    export_onnx_policy(two, cfg, str(d / "tqc_s1.onnx"), seed_index=1, env_cfg=PUSH)
    export_policy(two, cfg, str(d / "tqc_s1.msgpack"), seed_index=1, env_cfg=PUSH)
    out["tqc"] = (cfg, a, b)
    cfg, state = _agent_state("sac", Spec(4, 2), hidden=(16,))
    point = EnvConfig(**POINT_RUN["env"])
    export_onnx_policy(state, cfg, str(d / "point.onnx"), env_cfg=point)
    export_policy(state, cfg, str(d / "point.msgpack"), env_cfg=point)
    export_policy(state, cfg, str(d / "old.msgpack"))  # as files were written before they held the env config
    for name in ("point.onnx", "point.msgpack"):
        raw = (d / name).read_bytes()
        (d / f"cut_{name}").write_bytes(raw[: len(raw) // 2])
    return out


@pytest.mark.parametrize("algo", ["sac", "ddpg"])
def test_onnxruntime_actions_equal_load_policys(algo, files):
    d = files["dir"]
    obs = _obs(Spec(21, 3))
    sess = ort.InferenceSession(str(d / f"{algo}.onnx"), providers=["CPUExecutionProvider"])
    assert [i.name for i in sess.get_inputs()] == ["obs"] and [o.name for o in sess.get_outputs()] == ["action"]
    got = sess.run(["action"], {"obs": obs})[0]
    want = np.asarray(load_policy(str(d / f"{algo}.msgpack"))[0](obs))
    assert got.shape == (100, 3) and got.dtype == np.float32
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-5)
    assert np.std(want) > 0.01  # the actions vary: the comparison is not of constants
    # and the sampling-free policy both files hold is the agent's deterministic act
    cfg, state = files[algo]
    ref = make_agent(cfg).act(state, obs, jax.random.PRNGKey(9), True)
    np.testing.assert_allclose(want, np.asarray(ref), atol=1e-6)


def test_read_policy_gives_either_format_with_its_env_and_runs_under_jit(files):
    d = files["dir"]
    cfg, a, b = files["tqc"]
    onnx, mp = read_policy(str(d / "tqc_s1.onnx")), read_policy(str(d / "tqc_s1.msgpack"))
    assert (onnx.kind, mp.kind) == ("onnx", "msgpack")
    assert onnx.spec == mp.spec == Spec(21, 3) and onnx.env_cfg == mp.env_cfg == PUSH
    obs = _obs(Spec(21, 3), 8)
    in_jit = np.asarray(jax.jit(lambda o: onnx.policy(o) * 1.0)(obs))  # through jax.pure_callback
    np.testing.assert_allclose(in_jit, np.asarray(mp.policy(obs)), atol=1e-5)
    np.testing.assert_allclose(in_jit, np.asarray(deterministic_policy(cfg, b)(obs)), atol=1e-5)  # seed 1's
    assert not np.allclose(in_jit, np.asarray(deterministic_policy(cfg, a)(obs)), atol=1e-3)


def test_export_converts_a_msgpack_policy_file_to_onnx(files, tmp_path):
    """``mjx-push export policy.msgpack`` writes the same policy, env config included, as an ONNX file."""
    d = files["dir"]
    out = tmp_path / "converted.onnx"
    assert cli.run(export.main, [str(d / "tqc_s1.msgpack"), "--out", str(out)]) == 0
    mp, onnx = read_policy(str(d / "tqc_s1.msgpack")), read_policy(str(out))
    assert onnx.kind == "onnx" and onnx.spec == mp.spec and onnx.env_cfg == mp.env_cfg == PUSH
    obs = _obs(Spec(21, 3), 16)
    np.testing.assert_allclose(np.asarray(onnx.policy(obs)), np.asarray(mp.policy(obs)), atol=1e-5)
    assert cli.run(export.main, [str(d / "tqc_s1.msgpack"), "--format", "msgpack"]) == 2  # nothing to convert


def test_a_truncated_or_foreign_file_is_one_clear_error(files, capsys):
    d = files["dir"]
    with pytest.raises(UsageError, match="is not a readable ONNX file"):
        read_policy(str(d / "cut_point.onnx"))
    with pytest.raises(UsageError, match="is not a readable mjx-push policy file"):
        read_policy(str(d / "cut_point.msgpack"))
    import onnx

    other = onnx.helper.make_model(
        onnx.helper.make_graph(
            [onnx.helper.make_node("Relu", ["x"], ["y"])],
            "g",
            [onnx.helper.make_tensor_value_info("x", onnx.TensorProto.FLOAT, [1])],
            [onnx.helper.make_tensor_value_info("y", onnx.TensorProto.FLOAT, [1])],
        ),
        opset_imports=[onnx.helper.make_opsetid("", 17)],
        ir_version=8,
    )  # any runtime since 1.14 loads these
    onnx.save(other, str(d / "other.onnx"))
    with pytest.raises(UsageError, match="is not an exported mjx-push ONNX policy"):
        read_policy(str(d / "other.onnx"))
    for args, message in [
        (["--policy", str(d / "cut_point.onnx")], "is not a readable ONNX file"),
        (["--policy", str(d / "missing.onnx")], "must be a policy file"),
    ]:
        assert cli.run(evaluate.main, args) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and message in err and len(err.strip().splitlines()) == 1


def test_a_policy_of_another_task_is_refused(files, push_env):
    d = files["dir"]
    with pytest.raises(UsageError, match="is a policy for env.task='point'; the env here is env.task='push'"):
        check_policy_env(read_policy(str(d / "point.onnx")), PUSH, "point.onnx", push_env)
    with pytest.raises(UsageError, match="inputs of 4 and actions of 2; env.task='push' has 21 and 3"):
        check_policy_env(read_policy(str(d / "old.msgpack")), PUSH, "old.msgpack", push_env)


def test_evaluate_takes_either_format(files, tmp_path, capsys):
    d = files["dir"]
    env = make_env(EnvConfig(**POINT_RUN["env"]))
    by_onnx = evaluate.evaluate_policy(env, read_policy(str(d / "point.onnx")).policy, episodes=16, seed=3)
    by_msgpack = evaluate.evaluate_policy(env, read_policy(str(d / "point.msgpack")).policy, episodes=16, seed=3)
    assert by_onnx["success"] == by_msgpack["success"]
    assert by_onnx["final_distance"] == pytest.approx(by_msgpack["final_distance"], abs=1e-4)
    assert cli.run(evaluate.main, ["--policy", str(d / "point.onnx"), "--episodes", "16", "--seed", "3"]) == 0
    assert f"(onnx, env.task='point'): success {by_onnx['success']:.3f}" in capsys.readouterr().out
    # A push policy on a point run's env: one line, exit 2 (the run directory is read for its config only).
    write_run_config(build_config(POINT_RUN), str(tmp_path))
    assert cli.run(evaluate.main, [str(tmp_path), "--policy", str(d / "sac.onnx")]) == 2
    err = capsys.readouterr().err
    assert "is a policy for env.task='push'; the env here is env.task='point'" in err and "Traceback" not in err


def test_export_refuses_an_onnx_name_for_a_msgpack_file(tmp_path, capsys):
    assert cli.run(export.main, [str(tmp_path), "--format", "msgpack", "--out", str(tmp_path / "x.onnx")]) == 2
    assert "name an ONNX file *.onnx" in capsys.readouterr().err


@pytest.mark.slow
def test_export_cli_onnx_of_a_trained_run(tmp_path, capsys):
    """``mjx-push export --format onnx`` of a point run's checkpoint: onnxruntime gives its seed's actions."""
    run_dir = str(tmp_path)
    run(build_config(POINT_RUN), run_dir)
    assert cli.run(export.main, [run_dir, "--format", "onnx", "--seed-index", "1"]) == 0
    path = os.path.join(run_dir, "policy_s1.onnx")
    env_cfg, policy = checkpoint_policy(run_dir, 1)
    assert read_policy(path).env_cfg == env_cfg
    obs = _obs(Spec(4, 2))
    sess = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
    np.testing.assert_allclose(sess.run(["action"], {"obs": obs})[0], np.asarray(policy(obs)), atol=1e-5)
    assert cli.run(evaluate.main, [run_dir, "--policy", path, "--episodes", "8"]) == 0


def test_video_reads_either_format_and_renders_its_task(files, tmp_path, capsys):
    import imageio.v3 as iio

    from agents.tools import video

    d = files["dir"]
    for name in ("point.onnx", "point.msgpack"):  # the file's own env config says it is the point task
        out = tmp_path / f"{name}.gif"
        args = ["--policy", str(d / name), "--out", str(out), "--episodes", "2", "--width", "64", "--height", "48"]
        assert cli.run(video.main, args) == 0, capsys.readouterr().err
        frames = iio.imread(out)  # the point task's frames: the plane from above, 2 tiles
        assert frames.ndim == 4 and frames.shape[1:3] == (48, 2 * 64 + 2) and frames.std() > 10
    assert cli.run(video.main, ["--policy", str(d / "cut_point.onnx"), "--out", str(tmp_path / "v.mp4")]) == 2
    assert "is not a readable ONNX file" in capsys.readouterr().err


@pytest.mark.slow
def test_video_of_an_onnx_policy(files, tmp_path):
    from agents.tools import video

    written = video.make_video(
        None, str(tmp_path / "v.gif"), episodes=2, policy_path=str(files["dir"] / "sac.onnx"), width=64, height=48
    )
    assert written == [str(tmp_path / "v.gif")] and os.path.getsize(written[0]) > 1000
