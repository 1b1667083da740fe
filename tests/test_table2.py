"""mjx-push table2: the report's Table 2 as three train processes, stopped and continued."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from agents.tools.table2 import run_args

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_run_args_set_table1_and_let_the_user_replace_a_default():
    args = run_args("tqc", "runs/t2", 5, ["train.num_envs=4", "env=point"])
    assert args[0] == "algo=tqc" and "train.num_seeds=5" in args and "train.update_unroll=4" in args
    assert "train.num_envs=4" in args and "train.num_envs=64" not in args  # one value per key
    assert args[-2:] == [f"hydra.run.dir={os.path.join('runs/t2', 'tqc')}", "resume=auto"]


def test_table2_refuses_a_bad_override_once_before_starting_anything(tmp_path):
    p = subprocess.run(
        [sys.executable, "-m", "agents", "table2", "--out", str(tmp_path / "t2"), "train.num_env=4"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2 and p.stderr.startswith("error: train.num_env is not a setting"), p.stderr
    assert not (tmp_path / "t2").exists()


TABLE2_STEPS = 16000  # env steps of each run: with the programs cached, ~10 s of training each on 2 cores


def _training(run_dir) -> bool:
    try:
        return any(l.startswith("[#") or l.startswith("[-") for l in open(os.path.join(run_dir, "train.log")))
    except OSError:
        return False


@pytest.mark.parametrize(
    "algos,overrides,message",
    [
        (["ddpg", "sac", "tqc"], ["train.batch_size=-1"], "algo=ddpg: train.batch_size=-1 is not allowed"),
        (
            ["tqc", "sac"],
            ["agent.n_quantiles=10"],
            "agent.n_quantiles is read only by algo=tqc",
        ),  # tqc's key, not sac's
    ],
)
def test_check_runs_refuses_what_any_run_would_refuse(algos, overrides, message, tmp_path):
    import re

    from agents.errors import UsageError
    from agents.tools.table2 import check_runs

    with pytest.raises(UsageError, match=re.escape(message)):
        check_runs(algos, str(tmp_path), 5, overrides)
    assert not os.listdir(tmp_path)  # nothing started


def test_check_runs_refuses_other_settings_for_a_table_already_there(tmp_path):
    import dataclasses

    from agents.errors import UsageError
    from agents.host.settings import compose_config
    from agents.tools.table2 import check_runs, run_args

    stored = compose_config(run_args("ddpg", str(tmp_path), 5, [])[:-2])  # as train.py composes it
    os.makedirs(tmp_path / "ddpg")
    json.dump(dataclasses.asdict(stored), open(tmp_path / "ddpg" / "config.json", "w"))
    check_runs(["ddpg"], str(tmp_path), 5, [])  # the same settings: it continues
    with pytest.raises(UsageError, match=r"train\.num_envs: stored 64, given 8.*another --out"):
        check_runs(["ddpg"], str(tmp_path), 5, ["train.num_envs=8"])


def test_table2_stops_both_runs_with_a_checkpoint_on_ctrl_c_and_the_same_command_finishes_them(
    tmp_path, point_smoke_sweep
):
    """Stopped by SIGHUP (the terminal closed), which the launcher handles as Ctrl-C and SIGTERM. The runs have the
    smoke sweep's programs (point_smoke_sweep puts them in the session's compilation cache), so both start
    training within seconds of each other and a short run is still in training in both when the signal comes."""
    out = tmp_path / "t2"
    cmd = [
        sys.executable,
        "-m",
        "agents",
        "table2",
        "--out",
        str(out),
        "--algos",
        "ddpg",
        "sac",
        "--seeds",
        "1",
        "--poll",
        "1",
        "env=point",
        "preset=cpu_smoke",
        "train.num_envs=4",
        "train.update_unroll=1",
        f"train.total_env_steps={TABLE2_STEPS}",
        "tensorboard=false",
    ]
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    p = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.time() + 400
    while time.time() < deadline and not all(_training(out / a) for a in ("ddpg", "sac")) and p.poll() is None:
        time.sleep(0.5)
    p.send_signal(signal.SIGHUP)
    text = p.communicate(timeout=300)[0]
    assert p.returncode == 128 + signal.SIGHUP, text
    assert "The same command continues them" in text
    for algo in ("ddpg", "sac"):
        s = json.load(open(out / algo / "summary.json"))
        assert s["stopped_by"] == "SIGINT" and not s["complete"] and s["env_steps"] < TABLE2_STEPS, (algo, s)
        assert os.listdir(out / algo / "checkpoints")
    p = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    for algo in ("ddpg", "sac"):
        s = json.load(open(out / algo / "summary.json"))
        assert s["complete"] and s["env_steps"] >= TABLE2_STEPS and s["algo"] == algo, (algo, s)
        assert "resumed" in open(out / algo / "train.log").read()
    assert (out / "table2.png").exists()
    assert "| DDPG |" in p.stdout and "| SAC |" in p.stdout, p.stdout
