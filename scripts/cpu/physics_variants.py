"""Physics choices for the report dynamics, each measured for fidelity and speed.

    python scripts/cpu/physics_variants.py --fidelity mujoco --speed 64    # CPU: C-backend fidelity, MJX speed at 64
    python scripts/cpu/physics_variants.py --fidelity none --speed 16384 65536     # GPU: MJX speed only
    python scripts/cpu/physics_variants.py --only default iter2_ls3 --fidelity mjx

A variant edits the push model's MjSpec (or EnvConfig) before the env is built; ``default`` is the
shipped scene (condim 6 cube-floor, condim 3 at the fingers and hand). Fidelity: the
figures of ``python -m mjx_push.fidelity --every 4 --episodes 100`` on the chosen backend (MuJoCo C
replays the same model as MJX to within 0.5 mm of free-move ee position; tests/test_fidelity.py).
Speed: ``python -m mjx_push.tools.benchmark``'s rollout of MJX, control steps/s, 10 control steps timed.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

import jax
import mujoco

from mjx_push.config import EnvConfig
from mjx_push.tasks.push import PushEnv
from mjx_push.tasks.scene import pair
from mjx_push.tools import fidelity
from mjx_push.tools.benchmark import make_rollout


def _pairs(condim_map):
    def edit(spec):
        for p in spec.pairs:
            if p.name in condim_map:
                p.condim = condim_map[p.name]

    return edit


def _hull(n_keep):
    """Keep the fingers hull's 4 base corners and the 4 outermost fingertip corners (8 vertices)."""

    def edit(spec):
        mesh = spec.mesh("fingers")
        v = list(mesh.uservert)
        pts = [v[i : i + 3] for i in range(0, len(v), 3)]
        keep = pts[:4] + pts[-4:] if n_keep == 8 else pts[:4] + pts[12:]
        mesh.uservert = [c for p in keep for c in p]

    return edit


def _drop_pair(name):
    def edit(spec):
        spec.delete(pair(spec, name))

    return edit


def _disable(bit):
    def edit(spec):
        spec.option.disableflags |= bit

    return edit


def _cone_elliptic(spec):
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC


VARIANTS = {  # name: (spec edit or None, EnvConfig overrides)
    "default": (None, {}),
    "iter3_ls4": (None, dict(solver_iterations=3, ls_iterations=4)),
    "iter2_ls3": (None, dict(solver_iterations=2, ls_iterations=3)),
    "iter4_ls3": (None, dict(solver_iterations=4, ls_iterations=3)),
    "iter1_ls3": (None, dict(solver_iterations=1, ls_iterations=3)),
    "substeps32_dt0.01": (None, dict(n_substeps=32, timestep=0.01)),
    "substeps20_dt0.016": (None, dict(n_substeps=20, timestep=0.016)),
    "fingers_condim6": (_pairs({"fingers_object": 6, "hand_object": 6}), {}),
    "fingers_condim4": (_pairs({"fingers_object": 4, "hand_object": 4}), {}),
    "floor_condim4": (_pairs({"object_floor": 4}), {}),
    "floor_condim3": (_pairs({"object_floor": 3}), {}),
    "all_condim4": (_pairs({"object_floor": 4, "fingers_object": 4, "hand_object": 4}), {}),
    "hull_12_vertices": (_hull(12), {}),
    "hull_8_vertices": (_hull(8), {}),
    "no_hand_pair": (_drop_pair("hand_object"), {}),
    "no_joint_limits": (_disable(mujoco.mjtDisableBit.mjDSBL_LIMIT), {}),
    "elliptic_cone": (_cone_elliptic, {}),
    "floor_condim3_ls3": (_pairs({"object_floor": 3}), dict(ls_iterations=3)),
}


def build_env(name: str, backend: str):
    edit, overrides = VARIANTS[name]
    cfg = dataclasses.replace(EnvConfig(task="push", backend=backend), **overrides)

    class Variant(PushEnv):
        def edit_spec(self, spec):
            if edit is not None:
                edit(spec)

    return Variant(cfg)


FIGURES = [  # (section, key, scale, format)
    ("transitions", "cube_disp_err_mm_p50", 1, "{:.1f}"),
    ("transitions", "cube_disp_err_mm_p90", 1, "{:.0f}"),
    ("transitions", "cube_ori_err_deg_p50", 1, "{:.1f}"),
    ("transitions", "cube_ori_err_deg_p90", 1, "{:.0f}"),
    ("transitions", "disp_ratio_p50", 1, "{:.2f}"),
    ("transitions", "missed_push_share", 100, "{:.1f}"),
    ("transitions", "free_ee_err_mm_p50", 1, "{:.2f}"),
    ("scripted_3cm", "success", 100, "{:.0f}"),
    ("scripted_5cm", "success", 100, "{:.0f}"),
    ("scripted_3cm", "frac_tilt_gt_57", 100, "{:.0f}"),
    ("scripted_5cm", "frac_tilt_gt_57", 100, "{:.0f}"),
    ("scripted_3cm", "cube_speed_end_mean", 1, "{:.4f}"),
]


def fidelity_row(env, every: int, episodes: int) -> list:
    ref = fidelity.load_transitions(every)
    tr = fidelity.transition_metrics(ref, fidelity.replay(env, ref))
    keys = jax.random.split(jax.random.PRNGKey(0), 3)
    ep = {
        n: fidelity.episode_figures(fidelity.episodes(env, pol, episodes, k))
        for (n, pol), k in zip(fidelity.policies(env).items(), keys)
    }
    res = {"transitions": tr, **ep}
    return [fmt.format(res[sec][key] * scale) for sec, key, scale, fmt in FIGURES]


def speed(env, batch: int, steps: int = 10) -> tuple:
    fn = make_rollout(env, batch, steps)
    t = time.perf_counter()
    jax.block_until_ready(fn(jax.random.PRNGKey(0)))
    compile_s = time.perf_counter() - t
    best, best_cpu = float("inf"), float("inf")
    for r in range(3):
        t, c = time.perf_counter(), time.process_time()
        jax.block_until_ready(fn(jax.random.PRNGKey(r + 1)))
        best, best_cpu = min(best, time.perf_counter() - t), min(best_cpu, time.process_time() - c)
    return batch * steps / best, batch * steps / best_cpu, compile_s


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--only", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    p.add_argument("--fidelity", choices=("mujoco", "mjx", "none"), default="mujoco")
    p.add_argument("--speed", type=int, nargs="*", default=[64], help="MJX batch sizes to time (none: skip)")
    p.add_argument("--every", type=int, default=4)
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    dev = jax.devices()[0]
    print(
        f"device {dev.platform} {dev.device_kind}  jax {jax.__version__}  mujoco {mujoco.__version__}  "
        f"fidelity on {args.fidelity} (every {args.every}, {args.episodes} episodes)"
    )
    head = ["variant"]
    if args.fidelity != "none":
        head += [f"{s}.{k}" for s, k, _, _ in FIGURES]
    head += [f"MJX @{b}: ctrl steps/s, per CPU-s, compile s" for b in args.speed]
    print("| " + " | ".join(head) + " |\n|" + " --- |" * len(head), flush=True)
    rows = {}
    for name in args.only:
        row = [name]
        if args.fidelity != "none":
            row += fidelity_row(build_env(name, args.fidelity), args.every, args.episodes)
        if args.speed:
            env = build_env(name, "mjx")
            for b in args.speed:
                rate, rate_cpu, comp = speed(env, b)
                row.append(f"{rate:,.0f}, {rate_cpu:,.0f}, {comp:.0f}")
        rows[name] = row
        print("| " + " | ".join(row) + " |", flush=True)
    if args.json:
        json.dump({"head": head, "rows": rows}, open(args.json, "w"), indent=1)


if __name__ == "__main__":
    main()
