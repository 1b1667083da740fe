"""The ``mjx-push`` command (``python -m agents`` uninstalled), one subcommand per tool; a command's module is
imported only when it runs, so ``--help`` and a bad command line cost no JAX import."""

from __future__ import annotations

import importlib
import os
import sys

# name: (module, its main(argv), one line of help); "benchmark" has its own table
BENCHMARKS = {
    "env": (
        "mjx_push.tools.benchmark",
        "env throughput: control and physics steps/s per batch size (--batch-sizes 1 16 64)",
    ),
    "train": (
        "agents.tools.benchmark",
        "a run's pieces: compile time, rollout, update, chunk and evaluation "
        "throughput (train overrides: algo=sac train.num_envs=64)",
    ),
    "update": (
        "agents.tools.profile_update",
        "gradient steps/s and GPU kernels per step of the update loop (--seeds 5 20 --unroll 1 4)",
    ),
}
COMMANDS = {
    "train": (
        "agents.train",
        "train DDPG / SAC / TQC with HER; Hydra overrides, as python train.py (algo=sac env=point)",
    ),
    "evaluate": ("agents.tools.evaluate", "success rate and final distance of a run's checkpoint or a policy file"),
    "export": ("agents.tools.export", "a run's policy as one file: msgpack (load_policy) or ONNX"),
    "video": ("agents.tools.video", "deterministic episodes of a run or a policy file rendered to MP4 / GIF"),
    "plot": ("agents.tools.plot", "learning curves (mean and band over seeds) and the success table of runs"),
    "table2": ("agents.tools.table2", "the report's Table 2: DDPG, SAC and TQC x 5 seeds, then the table and figure"),
    "benchmark": (BENCHMARKS, "throughput: benchmark env (the env), train (a run's pieces), update (gradient steps)"),
    "fidelity": ("mjx_push.tools.fidelity", "the env's physics against the report env's recorded transitions"),
}


def _dispatch(prog: str, table: dict, argv: list) -> int:
    if not argv or argv[0] in ("-h", "--help") or (argv[0] == "--version" and table is COMMANDS):
        from mjx_push import __version__  # no JAX import

        if argv[:1] == ["--version"]:
            print(f"mjx-push {__version__}")
            return 0
        about = f"Goal-conditioned manipulation on MJX: DDPG, SAC and TQC with in-graph HER (mjx-push {__version__})."
        lines = [f"usage: {prog} <command> [<args>]", "", *([about, ""] if table is COMMANDS else []), "commands:"]
        lines += [f"  {name:<{max(map(len, table)) + 2}}{entry[1]}" for name, entry in table.items()]
        print(
            "\n".join(lines + ["", f"{prog} <command> --help: the command's own arguments."]),
            file=sys.stdout if argv else sys.stderr,
        )
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in table:
        from fieldcheck import did_you_mean  # no JAX import

        hint = did_you_mean(name, table)
        choose = f"choose one of {', '.join(table)} ({prog} --help)"
        print(f"{prog}: {name!r} is not a command; {hint + ' ' if hint else ''}{choose}", file=sys.stderr)
        return 2
    target = table[name][0]
    if isinstance(target, dict):
        return _dispatch(f"{prog} {name}", target, rest)
    sys.argv[0] = f"{prog} {name}"  # argparse's and Hydra's usage lines name the command
    if target == "agents.train":
        importlib.import_module(target).main(rest)  # its own exit codes (Hydra's command line, signals)
        return 0
    from agents.tools.cli import run

    return run(importlib.import_module(target).main, rest)


def main(argv=None) -> int:
    """``mjx-push <command> <args>``: run the command, return its exit code."""
    try:
        prog = "mjx-push" if os.path.basename(sys.argv[0]).startswith("mjx-push") else "python -m agents"
        return _dispatch(prog, COMMANDS, list(sys.argv[1:] if argv is None else argv))
    except BrokenPipeError:  # the reader of the output went (``mjx-push --help | head``)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        return 1


if __name__ == "__main__":
    sys.exit(main())
