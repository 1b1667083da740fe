"""Learning curves and a success table from run directories.

    python -m agents.plot runs/a runs/b --out docs/curves.png [--labels SAC TQC]

Each run's ``metrics.jsonl`` holds per-seed evaluation success; runs with the same label
(default: the algorithm) are pooled, and the plot shows the mean over seeds with a band of
one standard deviation (and the min-max range, lighter).
"""

from __future__ import annotations

import argparse
import json
import os
from collections import defaultdict

import numpy as np


def read_run(run_dir: str):
    """(label, env_steps (C,), success (C, S)) of one run directory."""
    recs = [json.loads(l) for l in open(os.path.join(run_dir, "metrics.jsonl")) if l.strip()]
    cfg = json.load(open(os.path.join(run_dir, "config.json")))
    steps = np.array([r["env_steps"] for r in recs])
    succ = np.array([np.atleast_1d(r["eval_success"]) for r in recs], dtype=float)
    label = cfg["agent"]["algo"].upper()
    if cfg["train"].get("her_strategy") == "none":
        label += " (no HER)"
    return label, steps, succ


def pool(runs):
    """Group runs by label; seeds of runs with the same label and steps are concatenated."""
    groups = defaultdict(list)
    for label, steps, succ in runs:
        groups[label].append((steps, succ))
    out = {}
    for label, items in groups.items():
        n = min(len(s) for s, _ in items)
        steps = items[0][0][:n]
        out[label] = (steps, np.concatenate([s[:n] for _, s in items], axis=1))
    return out


def first_reach(steps, mean, thr):
    idx = np.nonzero(mean >= thr)[0]
    return int(steps[idx[0]]) if len(idx) else None


def table(pooled) -> str:
    lines = ["| algorithm | seeds | final success (%) | steps to 50% | to 90% | to 95% |", "|---|---|---|---|---|---|"]
    for label, (steps, succ) in pooled.items():
        mean = succ.mean(1)
        f = succ[-1] * 100
        reach = [first_reach(steps, mean, t) for t in (0.5, 0.9, 0.95)]
        reach_s = [f"{r:,}" if r is not None else "not reached" for r in reach]
        lines.append(f"| {label} | {succ.shape[1]} | {f.mean():.1f} ± {f.std():.1f} | " + " | ".join(reach_s) + " |")
    return "\n".join(lines)


def plot(pooled, out: str, title: str = "FrankaPush, sparse reward + HER") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    for label, (steps, succ) in pooled.items():
        mean, std = succ.mean(1), succ.std(1)
        (line,) = ax.plot(steps, mean, label=f"{label} ({succ.shape[1]} seeds)")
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
    p.add_argument("--title", default="FrankaPush, sparse reward + HER")
    a = p.parse_args(argv)
    runs = [read_run(d) for d in a.run_dirs]
    if a.labels:
        if len(a.labels) != len(runs):
            p.error(f"--labels has {len(a.labels)} entries; it needs one per run dir ({len(runs)})")
        runs = [(l, s, x) for l, (_, s, x) in zip(a.labels, runs)]
    pooled = pool(runs)
    plot(pooled, a.out, a.title)
    print(table(pooled))
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
