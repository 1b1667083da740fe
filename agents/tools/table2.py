"""The report's Table 2 in one command: DDPG, SAC and TQC at Table 1 settings, as three ``mjx-push train``
processes started together, then the table and the figure (``mjx-push plot``).

    mjx-push table2                        # runs/table2/{ddpg,sac,tqc}, then runs/table2/table2.png
    mjx-push table2 --out runs/t2 train.total_env_steps=200000   # overrides go to all three runs
    mjx-push table2 --sequential           # one after the other (e.g. on a CPU)

On an NVIDIA GPU they share the card through CUDA MPS if installed (``--no-mps``: time-sliced), each with
``XLA_PYTHON_CLIENT_MEM_FRACTION=0.28`` unless set. Each run (``<out>/<algo>``) has ``resume=auto``: Ctrl-C or
SIGTERM stops all three with a checkpoint, and the same command continues them."""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import time

# the directory this code was imported from: the processes it starts run the same code, installed or not
CODE_DIR = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ALGOS = ("ddpg", "sac", "tqc")
MEM_FRACTION = "0.28"  # of the GPU memory per process (JAX would preallocate 75% each)


def table1_overrides(num_seeds: int) -> list:
    """Table 1 settings (agents/config.py's defaults) with docs/RESULTS.md's Table 2 deviations."""
    return ["train.num_envs=64", f"train.num_seeds={num_seeds}", "train.update_unroll=4"]


def command(name: str, *args) -> list:
    """``mjx-push <name> <args>`` with this interpreter (installed or not)."""
    return [sys.executable, "-m", "agents", name, *args]


def run_args(algo: str, out: str, num_seeds: int, overrides: list) -> list:
    """The train command's arguments for one algorithm's run; the user's overrides replace the defaults."""
    given = {o.split("=", 1)[0] for o in overrides}
    base = [o for o in table1_overrides(num_seeds) if o.split("=", 1)[0] not in given]
    return [f"algo={algo}", *base, *overrides, f"hydra.run.dir={os.path.join(out, algo)}", "resume=auto"]


def check_runs(algos, out: str, num_seeds: int, overrides: list) -> None:
    """UsageError, before any run starts, for what the train command would refuse: a bad key or value for any
    algorithm, or a run in ``<out>/<algo>`` started with other settings."""
    from agents.errors import UsageError
    from agents.host.rundir.config import config_differences, holds_run, load_run_config
    from agents.host.settings import compose, from_hydra

    for algo in algos:
        composed = compose(run_args(algo, out, num_seeds, overrides)[:-2])  # without hydra.run.dir and resume
        try:
            given = from_hydra(composed)
        except ValueError as e:
            raise UsageError(f"algo={algo}: {e}") from e
        run_dir = os.path.join(out, algo)
        if holds_run(run_dir):
            diff = config_differences(given, load_run_config(run_dir))
            if diff:
                raise UsageError(
                    f"{run_dir} holds a run started with other settings ({'; '.join(diff)}): give the "
                    f"same settings to continue that table, or another --out for a new one"
                )


def _start_mps(out: str, env: dict, stream) -> bool:
    """Start a CUDA MPS daemon of our own for the processes given ``env`` (files under ``out``); True if it runs."""
    ctl = shutil.which("nvidia-cuda-mps-control")
    if ctl is None or shutil.which("nvidia-smi") is None:
        return False
    pipe, log = os.path.join(out, ".mps", "pipe"), os.path.join(out, ".mps", "log")
    os.makedirs(pipe, exist_ok=True)
    os.makedirs(log, exist_ok=True)
    env.update(CUDA_MPS_PIPE_DIRECTORY=pipe, CUDA_MPS_LOG_DIRECTORY=log)
    p = subprocess.run([ctl, "-d"], env=env, capture_output=True, text=True)
    if p.returncode != 0:
        _say(
            stream,
            f"note: the CUDA MPS daemon did not start ({(p.stderr or p.stdout).strip()}); the runs "
            f"time-slice the GPU instead",
        )
        env.pop("CUDA_MPS_PIPE_DIRECTORY")
        env.pop("CUDA_MPS_LOG_DIRECTORY")
        return False
    return True


def _stop_mps(env: dict) -> None:
    subprocess.run(["nvidia-cuda-mps-control"], input="quit\n", env=env, capture_output=True, text=True)


def _error_line(path: str) -> str:
    """': <the last error line>' of a run's output file, or ''."""
    try:
        with open(path) as f:
            lines = [l.strip() for l in f if l.startswith(("config error:", "error:")) or "Error:" in l]
    except OSError:
        return ""
    return f": {lines[-1]}" if lines else ""


def _last_progress(run_dir: str) -> str:
    """The last progress line of a run's train.log ('' before there is one)."""
    try:
        with open(os.path.join(run_dir, "train.log")) as f:
            lines = [l.rstrip() for l in f if l.startswith(("[", "compiling", "done", "stopped")) and "INFO" not in l]
    except OSError:
        return ""
    return lines[-1] if lines else ""


def _say(stream, msg: str) -> None:
    """Print a line; a terminal gone must not stop the launcher from waiting for its runs to checkpoint."""
    try:
        print(msg, file=stream, flush=True)
    except OSError:
        pass


def launch(
    algos,
    out: str,
    num_seeds: int,
    overrides: list,
    sequential: bool,
    mps: bool,
    poll_s: float = 30.0,
    stream=sys.stdout,
) -> int:
    """Run and watch the train command of each algorithm; the exit code: 0 all finished, 128 + signal the user
    stopped them (the same call continues them), 1 one failed."""
    os.makedirs(out, exist_ok=True)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (CODE_DIR, os.environ.get("PYTHONPATH")) if p))
    if not sequential:
        env.setdefault("XLA_PYTHON_CLIENT_MEM_FRACTION", MEM_FRACTION)
    mps_on = mps and not sequential and _start_mps(out, env, stream)
    _say(
        stream,
        f"table2: {', '.join(algos)} -> {out}/<algo> ({'one after the other' if sequential else 'together'}"
        f"{', sharing the GPU through CUDA MPS' if mps_on else ''}); progress in {out}/<algo>/train.log",
    )
    procs, logs, stop = {}, [], []

    def on_signal(signum, _frame):  # forwarded once per signal; a run checkpoints on the first
        stop.append(signum)
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)

    # SIGHUP too: a closed terminal must not leave the runs training unwatched
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    start = time.time()
    try:
        queue = list(algos)
        while (queue and not stop) or any(p.poll() is None for p in procs.values()):
            while queue and not stop and (not sequential or all(p.poll() is not None for p in procs.values())):
                algo = queue.pop(0)
                log = open(os.path.join(out, f"{algo}.out"), "a")
                logs.append(log)
                procs[algo] = subprocess.Popen(
                    command("train", *run_args(algo, out, num_seeds, overrides)),
                    env=env,
                    stdout=log,
                    stderr=subprocess.STDOUT,
                    start_new_session=True,
                )  # the terminal's Ctrl-C reaches us only
            t = time.time()
            while time.time() - t < poll_s and any(p.poll() is None for p in procs.values()):
                time.sleep(0.5)
            _say(stream, f"-- {time.time() - start:,.0f}s")
            for algo, p in procs.items():
                state = "running" if p.poll() is None else f"exit {p.returncode}"
                _say(stream, f"  {algo:4s} {state:8s} {_last_progress(os.path.join(out, algo))[:150]}")
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        for f in logs:
            f.close()
        if mps_on:
            _stop_mps(env)
    _say(stream, f"table2: {time.time() - start:,.0f}s wall-clock for {', '.join(procs)}")
    if stop:
        _say(
            stream,
            "table2: stopped; the runs that were training saved a checkpoint of their last chunk. "
            "The same command continues them.",
        )
        return 128 + stop[0]
    failed = {a: p.returncode for a, p in procs.items() if p.returncode != 0}
    if failed:
        for a, c in failed.items():
            log = os.path.join(out, a + ".out")
            _say(stream, f"table2: the {a} run failed (exit {c}){_error_line(log)}; its output: {log}")
        return 1
    p = subprocess.run(
        command("plot", *(os.path.join(out, a) for a in algos), "--out", os.path.join(out, "table2.png")), env=env
    )
    return p.returncode


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("overrides", nargs="*", help="Hydra-style overrides for all three runs, as for mjx-push train")
    p.add_argument("--out", default="runs/table2", help="parent directory of the three run directories")
    p.add_argument("--algos", nargs="+", default=list(ALGOS), choices=ALGOS)
    p.add_argument("--seeds", type=int, default=5, help="vmapped seeds per algorithm (Table 2: 5)")
    p.add_argument("--sequential", action="store_true", help="one run after the other instead of together")
    p.add_argument("--no-mps", action="store_true", help="do not start a CUDA MPS daemon")
    p.add_argument("--poll", type=float, default=30.0, help="seconds between progress lines")
    a = p.parse_intermixed_args(argv)  # overrides before, between or after the options
    if a.seeds < 1:
        p.error(f"--seeds={a.seeds} is not allowed; it must be >= 1")
    if a.poll <= 0:
        p.error(f"--poll={a.poll} is not allowed; it must be > 0 (seconds)")
    own = ("algo", "resume", "hydra.run.dir", "train.num_seeds")
    bad = [o for o in a.overrides if "=" not in o or o.split("=", 1)[0] in own]
    if bad:
        p.error(
            f"{bad[0]!r} is not allowed here: give key=value overrides other than algo, resume, hydra.run.dir "
            f"(this tool sets those per run) and train.num_seeds (use --seeds)"
        )
    algos, out = list(dict.fromkeys(a.algos)), os.path.abspath(a.out)
    check_runs(algos, out, a.seeds, a.overrides)
    return launch(algos, out, a.seeds, a.overrides, a.sequential, not a.no_mps, a.poll)
