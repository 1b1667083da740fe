"""The package as a user installs it: the mjx-push command and its commands, and a wheel built from the
source tree that trains from another directory with nothing read from the checkout."""

import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig

import pytest
from conftest import ROOT

COMMANDS = ("train", "evaluate", "export", "video", "plot", "table2", "benchmark", "fidelity")


def _mjx_push() -> str:
    """The console script this interpreter's installation of the project made (pip install -e . or .)."""
    path = os.path.join(sysconfig.get_path("scripts"), "mjx-push")
    assert os.path.exists(path), f"{path} is missing: install the project (pip install -e '.[dev]') for its command"
    return path


def _run(cmd, timeout=120):
    return subprocess.run(
        cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout, env={**os.environ, "JAX_PLATFORMS": "cpu"}
    )


def test_mjx_push_help_lists_each_command_in_one_line():
    p = _run([_mjx_push(), "--help"])
    assert p.returncode == 0, p.stderr
    listed = re.findall(r"^  (\w+) +\S.*$", p.stdout, flags=re.M)
    assert tuple(listed) == COMMANDS, p.stdout
    p = _run([_mjx_push(), "benchmark", "--help"])
    assert p.returncode == 0 and re.findall(r"^  (\w+) +\S", p.stdout, flags=re.M) == ["env", "train", "update"], (
        p.stdout
    )
    p = _run([_mjx_push(), "evaluate", "--help"])  # a command's own arguments, under its name
    assert p.returncode == 0 and p.stdout.startswith("usage: mjx-push evaluate ") and "--episodes" in p.stdout, p.stdout
    p = _run([_mjx_push(), "trian"])
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "did you mean train?" in p.stderr, p.stderr


def test_a_bad_train_override_is_one_line_and_exit_2_before_jax_starts():
    child = (
        "import atexit, sys; atexit.register(lambda: print('jax imported:', 'jax' in sys.modules)); "
        "from agents.__main__ import main; sys.exit(main(['train', 'train.num_env=4']))"
    )
    p = _run([sys.executable, "-c", child])
    assert p.returncode == 2 and p.stdout.strip() == "jax imported: False", (p.stdout, p.stderr)
    assert p.stderr.count("\n") == 1 and p.stderr.startswith(
        "config error: train.num_env is not a setting; did you mean train.num_envs"
    ), p.stderr
    p = _run([_mjx_push(), "train", "train.batch_size=-1"])  # the installed command, the same line
    assert (
        p.returncode == 2
        and p.stderr == "config error: train.batch_size=-1 is not allowed; it must be an integer >= 1\n"
    ), p.stderr


def _source_copy(dest) -> str:
    """What a source distribution holds: pyproject.toml, README, LICENSE and the two packages."""
    src = os.path.join(dest, "src")
    os.makedirs(src)
    for f in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(os.path.join(ROOT, f), src)
    for pkg in ("agents", "mjx_push"):
        shutil.copytree(os.path.join(ROOT, pkg), os.path.join(src, pkg), ignore=shutil.ignore_patterns("__pycache__"))
    return src


@pytest.mark.slow
def test_the_wheel_installs_into_a_fresh_venv_and_trains_from_another_directory(tmp_path):
    """Built offline (--no-build-isolation: this environment's setuptools) from a copy of the source tree,
    installed without dependencies into a venv that sees this environment's packages, then trained with
    from an empty directory: its run directory goes there, and the code and configs come from the venv."""
    import setuptools

    assert int(setuptools.__version__.split(".")[0]) >= 77, "the wheel needs setuptools>=77: pip install -e '.[dev]'"
    wheels = tmp_path / "wheels"
    p = _run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            "-q",
            "-w",
            str(wheels),
            _source_copy(tmp_path),
        ],
        timeout=300,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    (wheel,) = wheels.iterdir()
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)], check=True, timeout=300)
    py = str(venv / "bin" / "python")
    p = _run([py, "-m", "pip", "install", "--no-deps", "--no-index", "-q", str(wheel)], timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr

    work = tmp_path / "work"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # nothing of the checkout on the path
    where = subprocess.run(
        [
            py,
            "-c",
            "import json, importlib.metadata as m, agents, agents.host.settings as s, "
            "mjx_push; print(json.dumps([agents.__file__, s.CONFIG_DIR, mjx_push.__version__, "
            "m.version('mjx-push'), m.metadata('mjx-push')['License-Expression']]))",
        ],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    agents_file, config_dir, version, dist_version, license_ = json.loads(where.stdout)
    site = str(venv / "lib")
    assert agents_file.startswith(site) and config_dir.startswith(site), (agents_file, config_dir)
    assert os.path.isfile(os.path.join(config_dir, "preset", "cpu_smoke.yaml"))
    assert version == dist_version and license_ == "Apache-2.0"

    p = subprocess.run(
        [str(venv / "bin" / "mjx-push"), "train", "env=point", "preset=cpu_smoke", "tensorboard=false"],
        cwd=work,
        env={**env, "JAX_PLATFORMS": "cpu"},
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    (run_dir,) = (work / "runs").iterdir()
    summary = json.load(open(run_dir / "summary.json"))
    assert summary["complete"] and summary["task"] == "point" and summary["env_steps"] == 800, summary
    assert (run_dir / "config.json").exists() and os.listdir(run_dir / "checkpoints")
    assert f"summary in {run_dir}/summary.json" in p.stdout
