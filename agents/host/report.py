"""What a run reports: each chunk's record, the first times success reached a level, and summary.json."""

from __future__ import annotations

from typing import Any, Dict, List

import jax
import numpy as np

from agents.config import Config, sweep_groups, swept
from agents.host.rundir.metrics import reached

THRESHOLDS = (0.5, 0.9, 0.95)  # eval success levels whose first env step and wall-clock are recorded


def summarise(m: Dict[str, Any]) -> Dict[str, Any]:
    """Per-seed metrics as lists, plus ``<key>_mean`` of every float and ``_std`` of the success rates."""
    out = {}
    for k, v in m.items():
        a = np.asarray(v)
        out[k] = a.tolist()
        if a.dtype.kind == "f":
            out[f"{k}_mean"] = float(a.mean())
            if k in ("eval_success", "train_success"):
                out[f"{k}_std"] = float(a.std())
    return out


def chunk_record(i: int, m, ev, wall_s: float, env_steps_per_s: float) -> Dict[str, Any]:
    """Chunk ``i``'s record: its training metrics ``m`` and evaluation ``ev`` (host arrays, per seed)."""
    rec = {"chunk": i + 1, **summarise(m)}
    rec["env_steps"] = int(np.asarray(m["env_steps"])[0])
    rec["grad_steps"] = int(np.asarray(m["grad_steps"])[0])
    rec["wall_s"], rec["env_steps_per_s"] = wall_s, env_steps_per_s
    rec.update(summarise(ev))
    return rec


def pending_to_json(pending: Dict[int, Dict[str, Any]]) -> Dict[str, Any]:
    """The chunks whose evaluation is in flight (chunk -> its training metrics, wall-clock and rate), as a
    checkpoint's JSON."""
    return {
        str(i): {"m": {k: np.asarray(v).tolist() for k, v in p["m"].items()}, "wall_s": p["wall_s"], "rate": p["rate"]}
        for i, p in pending.items()
    }


def pending_from_json(d: Dict[str, Any]) -> Dict[int, Dict[str, Any]]:
    """``pending_to_json``'s inverse."""
    return {
        int(i): {
            "m": {k: np.asarray(v) for k, v in p["m"].items()},
            "wall_s": float(p["wall_s"]),
            "rate": float(p["rate"]),
        }
        for i, p in d.items()
    }


def nonfinite(m: Dict[str, Any]) -> list:
    """The float metrics with a non-finite value, and nonfinite_params where a parameter is."""
    bad = [k for k in m if np.asarray(m[k]).dtype.kind == "f" and not np.all(np.isfinite(np.asarray(m[k])))]
    if "nonfinite_params" in m and np.any(np.asarray(m["nonfinite_params"]) > 0) and "nonfinite_params" not in bad:
        bad.append("nonfinite_params")
    return bad


def nonfinite_seeds(m: Dict[str, Any], keys: list) -> list:
    """The seeds (indices of the per-seed metrics' leading axis) where ``nonfinite`` finds any of ``keys``."""
    per_seed = {k: np.asarray(m[k]) for k in keys if np.ndim(m[k])}
    n = min((v.shape[0] for v in per_seed.values()), default=0)
    return [s for s in range(n) if nonfinite({k: v[s] for k, v in per_seed.items()})]


def by_group(success, cfg: Config) -> Dict[str, Any]:
    """Final eval success of each group of seeds with the same swept values."""
    if success is None:
        return {}
    s = np.atleast_1d(np.asarray(success, float))
    return {
        label: {"mean": float(s[idx].mean()), "std": float(s[idx].std()), "seeds": idx}
        for label, idx in sweep_groups(cfg.sweep, cfg.train.num_seeds)
    }


def mark_first(first: Dict[str, Any], success_mean: float, rec: Dict[str, Any]) -> None:
    """Record in ``first`` the env steps and wall-clock at which success first reached each threshold."""
    for thr in THRESHOLDS:
        key = f"first_{int(thr * 100)}"
        if key not in first and reached(success_mean, thr):
            first[key] = {"env_steps": rec["env_steps"], "wall_s": rec["wall_s"]}


def mark_reached(first: Dict[str, Any], rec: Dict[str, Any], cfg: Config) -> None:
    """``mark_first`` over all seeds, and per group of seeds with the same swept values."""
    mark_first(first, rec["eval_success_mean"], rec)
    if swept(cfg.sweep):
        groups = first.setdefault("by_group", {})
        for label, g in by_group(rec["eval_success"], cfg).items():
            mark_first(groups.setdefault(label, {}), g["mean"], rec)


def summary(cfg: Config, rec: Dict[str, Any], chunks: int, complete: bool, stopped_by, first, times) -> Dict[str, Any]:
    """summary.json; ``times``: compile_s, train_s and wall_s of the run."""
    tc = cfg.train
    return {
        "algo": cfg.agent.algo,
        "task": cfg.env.task,
        "physics": engine_name(cfg.env) or None,  # the engine env.backend resolved to (none for the point env)
        "num_seeds": tc.num_seeds,
        "num_envs": tc.num_envs,
        "complete": complete,
        "stopped_by": stopped_by,  # SIGTERM / SIGINT, stop_at_success, or None
        "chunks": chunks,
        "env_steps": rec.get("env_steps"),
        "grad_steps": rec.get("grad_steps"),
        "final_eval_success": rec.get("eval_success"),
        "final_eval_success_mean": rec.get("eval_success_mean"),
        "final_eval_success_std": rec.get("eval_success_std"),
        "eval_episodes": tc.eval_episodes,
        "sweep": {k: list(v) for k, v in swept(cfg.sweep)},
        "final_eval_success_by_group": by_group(rec.get("eval_success"), cfg),
        "first_reached": first,
        **times,
        "device": str(jax.devices()[0]),
        "device_kind": jax.devices()[0].device_kind,
        "jax": jax.__version__,
        "mujoco": _version("mujoco"),
    }


def _version(package: str):
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(package)
    except PackageNotFoundError:
        return None


def engine_name(env_cfg) -> str:
    """The physics engine an env config runs on, in words; "" for a task without one (the point env)."""
    from mjx_push.physics import resolve_backend
    from mjx_push.tasks import TASKS

    if not TASKS[env_cfg.task].physics:
        return ""
    return {"mujoco": "MuJoCo C physics", "mjx": "MJX physics", "warp": "MJX-Warp physics"}[
        resolve_backend(env_cfg.backend)
    ]


def opening_line(cfg: Config, n_chunks: int, per_chunk: int, compile_s: float) -> str:
    tc = cfg.train
    rounded = (
        ""
        if per_chunk == tc.eval_every
        else f" (train.eval_every={tc.eval_every} rounded to whole vector steps of {tc.num_envs} envs)"
    )
    engine = engine_name(cfg.env)
    engine = f" ({engine})" if engine else ""
    return (
        f"[{cfg.agent.algo}] {cfg.env.task}{engine}: {tc.num_seeds} seed(s) x {tc.num_envs} envs, {n_chunks} chunks of "
        f"{per_chunk} env steps{rounded}; compile+prefill {compile_s:.1f}s on {jax.devices()[0].platform}"
    )


def closing_lines(s: Dict[str, Any], cfg: Config, run_dir: str, ckpt_dir: str, n_chunks: int) -> List[str]:
    """What a run says at its end (``s``: its summary): why it stopped early, and its final success."""
    tc, stopped, lines = cfg.train, s["stopped_by"], []
    if stopped == "stop_at_success":
        confirmed = s.get("stop_confirmation")
        also = f" and over {confirmed['episodes']} more episodes per seed" if confirmed else ""
        lines.append(
            f"learned: eval success >= {tc.stop_at_success:g} in {tc.stop_patience} evaluations in a row{also}; "
            f"stopped after chunk {s['chunks']} of {n_chunks} ({s['env_steps']} env steps per seed). Its "
            f"checkpoint is in {ckpt_dir}; mjx-push train resume={run_dir} trains on."
        )
    elif stopped:
        lines.append(
            f"{stopped}: stopped after chunk {s['chunks']} of {n_chunks}; its checkpoint is in {ckpt_dir}. "
            f"Continue with: mjx-push train resume={run_dir}"
        )
    if s["final_eval_success_mean"] is None:
        return lines + [f"done: nothing to train; summary in {run_dir}/summary.json"]
    lines.append(
        f"{'stopped' if stopped in ('SIGTERM', 'SIGINT') else 'done'}: final eval success "
        f"{s['final_eval_success_mean']:.3f} (+- {s['final_eval_success_std']:.3f} over {s['num_seeds']} "
        f"seed(s)) after {s['env_steps']:,} env steps in {s['wall_s']:.0f}s; summary in {run_dir}/summary.json"
    )
    return lines + [
        f"  {label}: final eval success {g['mean']:.3f} (+- {g['std']:.3f}) over seeds {g['seeds']}"
        for label, g in (s["final_eval_success_by_group"] if s["sweep"] else {}).items()
    ]
