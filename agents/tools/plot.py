"""Learning curves and a success table from run directories.

    mjx-push plot runs/a runs/b --out docs/curves.png [--labels SAC TQC]

Runs with one label (default: the algorithm and the values a sweep varies) are pooled; the plot shows the mean
over seeds, a band of one standard deviation and the min-max range."""

from __future__ import annotations

import argparse
import json
import os
from collections import defaultdict

import numpy as np

from agents.host.rundir.metrics import reached, read_metrics
from mjx_push.tasks import DEFAULT, TASKS


def _group_label(algo: str, her_none: bool, swept: dict, varying: set) -> str:
    """ALGO, "(no HER)" for n_sampled_goal 0, and name=value of each swept name that differs between seeds."""
    label = algo.upper()
    k = swept.get("n_sampled_goal")
    if her_none or k == 0:
        label += " (no HER)"
    shown = {n: v for n, v in swept.items() if n in varying and not (n == "n_sampled_goal" and v == 0)}
    if shown:
        label += " " + ",".join(f"{n}={v:g}" for n, v in sorted(shown.items()))
    return label


def read_run_groups(run_dir: str):
    """[(label, env_steps (C,), success (C, S_group), wall_s (C,) since the run's start)], one per group of seeds
    sharing their swept values."""
    recs = read_metrics(run_dir)
    cfg = json.load(open(os.path.join(run_dir, "config.json")))
    steps = np.array([r["env_steps"] for r in recs])
    wall = np.array([r.get("wall_s", np.nan) for r in recs], dtype=float)
    succ = np.array([np.atleast_1d(r["eval_success"]) for r in recs], dtype=float)
    stored = cfg.get("sweep") or {}  # {name: values or null}, or [[name, values], ...] (the GPU runs in docs/results)
    sweep = {k: v for k, v in (stored.items() if isinstance(stored, dict) else stored) if v is not None}
    her_none = cfg["train"].get("her_strategy") == "none"
    varying = {n for n, v in sweep.items() if len(set(v)) > 1}
    if "n_sampled_goal" in sweep and len({k for k in sweep["n_sampled_goal"] if k != 0}) <= 1:
        varying.discard("n_sampled_goal")  # HER vs no HER is said by "(no HER)"
    out = {}
    for s in range(succ.shape[1]):
        label = _group_label(cfg["agent"]["algo"], her_none, {k: v[s] for k, v in sweep.items()}, varying)
        out.setdefault(label, []).append(s)
    return [(label, steps, succ[:, idx], wall) for label, idx in out.items()]


def pool(runs):
    """{label: (steps, success (C, S), wall_s of the first run)}, the seeds of runs with one label concatenated."""
    groups = defaultdict(list)
    for label, steps, succ, *wall in runs:
        groups[label].append((steps, succ, wall[0] if wall else np.full(len(steps), np.nan)))
    out = {}
    for label, items in groups.items():
        n = min(len(s) for s, _, _ in items)
        steps = items[0][0][:n]
        out[label] = (steps, np.concatenate([s[:n] for _, s, _ in items], axis=1), items[0][2][:n])
    return out


def _reach(steps, wall, mean, thr) -> str:
    idx = np.nonzero(reached(mean, thr))[0]
    if not len(idx):
        return "not reached"
    w = wall[idx[0]]
    return f"{int(steps[idx[0]]):,}" + ("" if np.isnan(w) else f" ({w:.0f} s)")


def table(pooled) -> str:
    """Markdown: final success (mean ± std over seeds) and the env steps (wall-clock) of the first 50/90/95%."""
    lines = [
        "| algorithm | seeds | env steps | final success (%) | first 50% | first 90% | first 95% |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, (steps, succ, wall) in pooled.items():
        mean = succ.mean(1)
        f = succ[-1] * 100
        reach = [_reach(steps, wall, mean, t) for t in (0.5, 0.9, 0.95)]
        lines.append(
            f"| {label} | {succ.shape[1]} | {int(steps[-1]):,} | {f.mean():.1f} ± {f.std():.1f} | "
            + " | ".join(reach)
            + " |"
        )
    return "\n".join(lines)


TASK_NAMES = {t.name: t.title for t in TASKS.values()}  # EnvConfig.task -> the task's title


def run_task(run_dir: str) -> str:
    """The env.task a run directory trained on."""
    with open(os.path.join(run_dir, "config.json")) as f:
        return json.load(f)["env"]["task"]


def default_title(tasks) -> str:
    return ", ".join(TASK_NAMES.get(t, t) for t in dict.fromkeys(tasks)) + ", sparse reward + HER"


def plot(pooled, out: str, title: str = default_title([DEFAULT])) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    for label, (steps, succ, _) in pooled.items():
        mean, std = succ.mean(1), succ.std(1)
        (line,) = ax.plot(steps, mean, label=f"{label} ({succ.shape[1]} seed{'s' if succ.shape[1] > 1 else ''})")
        ax.fill_between(steps, np.clip(mean - std, 0, 1), np.clip(mean + std, 0, 1), color=line.get_color(), alpha=0.25)
        ax.fill_between(steps, succ.min(1), succ.max(1), color=line.get_color(), alpha=0.08)
    ax.set_xlabel("env steps (per seed)")
    ax.set_ylabel("evaluation success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.set_title(title)
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dirs", nargs="+")
    p.add_argument("--out", default="curves.png")
    p.add_argument("--labels", nargs="*", default=None, help="one label per run dir (default: algorithm)")
    p.add_argument("--title", default=None, help="default: the runs' tasks, e.g. 'FrankaSlide, sparse reward + HER'")
    a = p.parse_args(argv)
    per_dir = [read_run_groups(d) for d in a.run_dirs]
    tasks = [run_task(d) for d in a.run_dirs]
    if len(set(tasks)) > 1:  # curves of several tasks: each label says its task
        per_dir = [[(f"{TASK_NAMES.get(t, t)} {gl}", s, x, w) for gl, s, x, w in g] for t, g in zip(tasks, per_dir)]
    if a.labels:
        if len(a.labels) != len(per_dir):
            p.error(f"--labels has {len(a.labels)} entries; it needs one per run dir ({len(per_dir)})")
        per_dir = [
            [(l if len(g) == 1 else f"{l} {gl}", s, x, w) for gl, s, x, w in g] for l, g in zip(a.labels, per_dir)
        ]
    runs = [r for g in per_dir for r in g]
    pooled = pool(runs)
    plot(pooled, a.out, a.title or default_title(tasks))
    print(table(pooled))
    print(f"wrote {a.out}")
