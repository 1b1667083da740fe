"""Evaluation CLI, policy export and plots on a tiny point-task run."""

import json
import os

import jax
import numpy as np
import pytest

from agents.algos import make_agent
from agents.config import build as build_config
from agents.host.policy import export_policy, load_agent, load_policy
from agents.host.runner import run
from agents.tools.evaluate import evaluate_run
from agents.tools.plot import main as plot_main

CFG = {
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


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = str(tmp_path_factory.mktemp("run"))
    run(build_config(CFG), d)
    return d


def test_evaluate_cli_writes_eval_json(run_dir):
    out = evaluate_run(run_dir, episodes=8)
    assert len(out["success"]) == 2 and 0.0 <= out["success_mean"] <= 1.0
    assert out["env_steps"] == 160
    assert json.load(open(os.path.join(run_dir, "eval.json")))["episodes_per_seed"] == 8


def test_exported_policy_gives_the_same_actions(run_dir, tmp_path):
    cfg, agent_state, _ = load_agent(run_dir)
    path = str(tmp_path / "p.msgpack")
    export_policy(agent_state, cfg.agent, path, seed_index=1)
    policy, spec = load_policy(path)
    obs = jax.random.normal(jax.random.PRNGKey(3), (5, spec.obs_size)) * 0.5
    agent = make_agent(cfg.agent)
    seed1 = jax.tree.map(lambda x: x[1], agent_state)
    ref = agent.act(seed1, obs, jax.random.PRNGKey(0), True)
    np.testing.assert_allclose(np.asarray(policy(obs)), np.asarray(ref), rtol=1e-6, atol=1e-6)
    # and it is seed 1's policy, not seed 0's
    seed0 = jax.tree.map(lambda x: x[0], agent_state)
    assert not np.allclose(np.asarray(agent.act(seed0, obs, jax.random.PRNGKey(0), True)), np.asarray(ref))


def test_load_policy_rejects_other_files(tmp_path):
    p = tmp_path / "x.msgpack"
    from flax import serialization

    p.write_bytes(serialization.msgpack_serialize({"format": "other"}))
    with pytest.raises(ValueError, match="not an exported"):
        load_policy(str(p))


def test_plot_writes_png_and_table(run_dir, tmp_path, capsys):
    out = str(tmp_path / "c.png")
    plot_main([run_dir, "--out", out])
    assert os.path.getsize(out) > 1000
    text = capsys.readouterr().out
    assert "| SAC | 2 |" in text
    plot_main([run_dir, "--out", out, "--labels", "mine"])
    assert "| mine | 2 |" in capsys.readouterr().out


@pytest.mark.parametrize(
    "stored",
    [
        {"n_sampled_goal": [4, 1, 0, 4], "tau": [0.05, 0.05, 0.05, 0.05], "gamma": None},  # config.json's sweep
        [
            ["n_sampled_goal", [4, 1, 0, 4]],
            ["tau", [0.05, 0.05, 0.05, 0.05]],
        ],  # the pairs layout of some docs/results/*/config.json
    ],
)
def test_plot_groups_a_sweep_by_its_values(tmp_path, stored):
    import json

    from agents.tools.plot import read_run_groups

    (tmp_path / "config.json").write_text(
        json.dumps({"agent": {"algo": "sac"}, "train": {"her_strategy": "future"}, "sweep": stored})
    )
    (tmp_path / "metrics.jsonl").write_text(
        json.dumps({"env_steps": 10, "wall_s": 1.0, "eval_success": [0.5, 0.25, 0.0, 0.75]}) + "\n"
    )
    groups = {label: succ[0].tolist() for label, _, succ, _ in read_run_groups(str(tmp_path))}
    assert groups == {"SAC n_sampled_goal=4": [0.5, 0.75], "SAC n_sampled_goal=1": [0.25], "SAC (no HER)": [0.0]}


def test_wandb_offline_logging(tmp_path, monkeypatch):
    monkeypatch.setenv("WANDB_SILENT", "true")
    cfg = build_config(
        {
            **CFG,
            "train": {**CFG["train"], "total_env_steps": 120},  # run_dir's programs, cached
            "wandb": {"enabled": True, "mode": "offline", "project": "t"},
        }
    )
    d = str(tmp_path / "w")
    run(cfg, d)
    (offline,) = [x for x in os.listdir(os.path.join(d, "wandb")) if x.startswith("offline-run-")]
    run_id = open(os.path.join(d, "wandb_id")).read().strip()
    assert offline.endswith(run_id)
    files = os.listdir(os.path.join(d, "wandb", offline))
    (log,) = [f for f in files if f.endswith(".wandb")]
    assert os.path.getsize(os.path.join(d, "wandb", offline, log)) > 0
    with pytest.raises(ValueError, match="wandb.mode='cloud' is not allowed"):
        build_config({**CFG, "wandb": {"enabled": True, "mode": "cloud"}})


def test_summary_and_table_agree_on_a_threshold_at_float32_rounding():
    """Seeds at 48/50/46/45/61 of 100 average exactly 50%, but their float32 rates sum to
    0.49999999 in float64: the run's summary.json and the plot table must both count it as 50%
    (a TQC run once had them three evaluations apart: 153,984 vs 159,936 steps)."""
    import numpy as np

    from agents.host.report import mark_first
    from agents.tools.plot import _reach

    # as the run's metrics.jsonl stores them (float32 means of 100 episodes, written as float64)
    rates = [0.47999998927116394, 0.5, 0.4599999785423279, 0.44999998807907104, 0.6100000143051147]
    mean32, mean64 = float(np.mean(np.asarray(rates, np.float32))), sum(rates) / len(rates)
    assert mean64 < 0.5  # the edge case is real
    first = {}
    mark_first(first, mean64, {"env_steps": 153_984, "wall_s": 202.0})
    assert first["first_50"]["env_steps"] == 153_984
    steps, wall = np.asarray([152_000, 153_984]), np.asarray([200.0, 202.0])
    assert _reach(steps, wall, np.asarray([0.474, mean64]), 0.5) == "153,984 (202 s)"
    assert _reach(steps, wall, np.asarray([0.474, mean32]), 0.5) == "153,984 (202 s)"
    assert _reach(steps, wall, np.asarray([0.474, 0.499]), 0.5) == "not reached"  # a real miss stays a miss


@pytest.mark.parametrize(
    "tool,args,message",
    [
        (
            "evaluate",
            ["{missing}"],
            "run_dir='{missing}' is not allowed; it must be a run directory holding config.json",
        ),
        ("export", ["{run}", "--seed-index", "2"], "--seed-index=2 is not allowed; the run has 2 seed(s) (0..1)"),
        ("plot", ["{missing}"], "holds no metrics.jsonl(.gz): it is not a run directory"),
        ("export", ["{damaged}"], "config.json: Expecting property name enclosed in double quotes"),
        ("evaluate", ["{not_a_config}"], "config.json: it is not a run's config (no env, agent, train section)"),
    ],
)
def test_tools_answer_a_wrong_path_or_index_with_one_line_and_exit_2(tool, args, message, run_dir, tmp_path, capsys):
    import importlib

    from agents.tools import cli

    damaged = tmp_path / "damaged"
    damaged.mkdir()
    (damaged / "config.json").write_text("{not json")
    not_a_config = tmp_path / "not_a_config"
    not_a_config.mkdir()
    (not_a_config / "config.json").write_text("[1, 2]")
    fill = lambda s: s.format(
        missing=str(tmp_path / "nothing"), run=run_dir, damaged=str(damaged), not_a_config=str(not_a_config)
    )
    main = importlib.import_module(f"agents.tools.{tool}").main
    assert cli.run(main, [fill(a) for a in args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and fill(message) in err and "Traceback" not in err


def test_a_value_error_that_is_not_the_users_keeps_its_traceback(capsys):
    """cli.run shortens only the tools' input errors: a ValueError from a bug (here raised the way JAX
    raises one for mismatched pytrees) must not turn into an 'error:' line that hides where it came from."""
    from agents.errors import UsageError
    from agents.tools import cli

    def buggy(argv):
        return jax.tree.map(lambda a, b: a, {"actor": 1}, {"critic": 1})

    with pytest.raises(ValueError, match="pytree structure"):
        cli.run(buggy, [])
    assert "error:" not in capsys.readouterr().err

    def bad_input(argv):
        raise UsageError("--thing=3 is not allowed; it must be 0 or 1")

    assert cli.run(bad_input, []) == 2
    assert capsys.readouterr().err == "error: --thing=3 is not allowed; it must be 0 or 1\n"


def test_plot_title_and_labels_name_the_task(run_dir, tmp_path, monkeypatch):
    """A slide run's figure is not titled FrankaPush; runs of several tasks are told apart."""
    import shutil

    from agents.tools import plot

    other = str(tmp_path / "slide_run")
    shutil.copytree(run_dir, other)
    cfg = json.load(open(os.path.join(other, "config.json")))
    cfg["env"]["task"] = "slide"
    json.dump(cfg, open(os.path.join(other, "config.json"), "w"))
    seen = {}
    monkeypatch.setattr(plot, "plot", lambda pooled, out, title: seen.update(title=title, labels=list(pooled)))
    plot.main([other, "--out", str(tmp_path / "a.png")])
    assert seen["title"] == "FrankaSlide, sparse reward + HER"
    plot.main([run_dir, other, "--out", str(tmp_path / "b.png")])
    assert seen["title"].startswith("PointReach, FrankaSlide") and seen["labels"] == [
        "PointReach SAC",
        "FrankaSlide SAC",
    ]


def test_benchmark_times_every_piece_and_its_rates_follow_from_the_times(tmp_path):
    """mjx-push benchmark train (the GPU plans' tool) runs end to end on a CPU: each piece compiled and
    timed, and every rate is its work over its time."""
    from agents.tools.benchmark import main as bench_main

    path = tmp_path / "bench.jsonl"
    bench_main(
        [
            "env=point",
            "preset=cpu_smoke",
            "agent.hidden_sizes=[8]",
            "--chunks",
            "1",
            "--json",
            str(path),
            "train.num_seeds=2",  # an override after the options counts too
        ]
    )
    (r,) = [json.loads(l) for l in open(path)]
    pieces = ("rollout", "update", "evaluate", "chunk_none", "chunk_after", "chunk_overlap")
    assert all(r[f"{p}_s"] > 0 and r[f"{p}_compile_s"] > 0 for p in pieces), r
    S, N, n = r["num_seeds"], r["num_envs"], r["chunk_vector_steps"]
    assert (S, N, n) == (2, 4, 50)  # eval_every 200 over 4 envs
    assert np.isclose(r["rollout_env_steps_per_s"], S * N * n / r["rollout_s"])
    assert np.isclose(r["update_grad_steps_per_s"], S * n * r["updates_per_vector_step"] / r["update_s"])
    for mode in ("none", "after", "overlap"):
        assert np.isclose(r[f"chunk_{mode}_env_steps_per_s"], S * N * n / r[f"chunk_{mode}_s"])
    for mode in ("after", "overlap"):
        assert np.isclose(r[f"eval_share_{mode}"], max(0.0, 1 - r["chunk_none_s"] / r[f"chunk_{mode}_s"]))
    assert r["overrides"][0] == "env=point" and "xla_flags" in r
    assert r["overlap_training_identical"] is True  # the same training to the bit, evaluating after or overlapping
    assert r["training_rel_diff_vs_none"] == {"after": 0.0, "overlap": 0.0}  # and as without evaluation
    assert r["training_rel_diff_none_again"] == 0.0  # the CPU repeats itself to the bit


def test_algorithms_trained_together_in_one_program_take_their_own_gradient_steps():
    """mjx-push benchmark update --together: SAC and DDPG in one program (one loop of both algorithms' steps, or
    their update loops in turn) end where each ends in a program of its own, to the bit on the CPU; the digest
    tells states apart."""
    from agents.tools import profile_update as pu
    from agents.training.loop import make_update

    extra = ["env=point", "preset=cpu_smoke", "agent.hidden_sizes=[8]"]
    setups = {a: pu._setup(a, 2, 2, extra) for a in ("sac", "ddpg")}

    def run(algos, how):
        s = [setups[a] for a in algos]
        args = [tuple(x[i] for x in s) for i in range(3, 7)]
        states, _ = jax.jit(pu.make_together([x[:3] for x in s], 4, 2, how))(*args)
        return [pu.params_sha(st) for st in states]

    both = run(["sac", "ddpg"], "steps")
    assert both == run(["sac"], "steps") + run(["ddpg"], "steps")
    loops = run(["sac", "ddpg"], "loops")
    tc, env, agent, states, bufs, keys, relabel = setups["sac"]
    alone, _ = jax.jit(jax.vmap(make_update(tc, env, agent, 4)))(states, bufs, keys, relabel)
    assert loops[0] == pu.params_sha(alone)
    assert len(set(both + loops)) == 4  # other keys or steps: other states
    with pytest.raises(ValueError, match="multiple of --unroll"):
        pu.make_together([], 5, 2, "steps")
    with pytest.raises(ValueError, match="choose one of"):
        pu.make_together([], 4, 2, "threads")


def test_compare_params_measures_how_far_two_saved_states_are_apart(tmp_path):
    """benchmark update --save-params / --compare: zero for the same states, the largest differences otherwise."""
    from agents.tools.profile_update import compare_params, save_params

    tree = {"w": np.ones((2, 3), np.float32), "n": np.array(3, np.int32)}
    save_params(tmp_path / "a.npz", tree)
    other = np.where(np.arange(6).reshape(2, 3) == 1, 1.5, 1.0).astype(np.float32)
    save_params(tmp_path / "b.npz", {"w": other, "n": tree["n"]})
    same = compare_params(tmp_path / "a.npz", tmp_path / "a.npz")
    assert same == {"max_abs_diff": 0.0, "max_rel_diff": 0.0, "leaves_differ": 0, "leaves": 2, "finite": True}
    r = compare_params(tmp_path / "a.npz", tmp_path / "b.npz")
    assert r["max_abs_diff"] == 0.5 and r["max_rel_diff"] == 0.5 and r["leaves_differ"] == 1
    save_params(tmp_path / "c.npz", {"w": tree["w"]})
    with pytest.raises(ValueError, match="different trees"):
        compare_params(tmp_path / "a.npz", tmp_path / "c.npz")
