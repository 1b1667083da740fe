"""Env throughput: ``jit(vmap(env.step))`` in a ``lax.scan`` of ``--steps`` control steps (random actions, no
auto-reset) on JAX's default device, per batch size, compile time apart; ``--kernels`` adds the GPU kernels of one
traced rollout per batch size (where the time goes).

    mjx-push benchmark env --batch-sizes 1 16 64 --steps 50 [--env.dynamics fast] [--env.n_substeps 20]
    mjx-push benchmark env --env.backend warp --batch-sizes 320 65536 --kernels 12
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import jax
import jax.numpy as jnp
import mujoco

from mjx_push.tools.cli import add_env_options, env_config


def _parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--batch-sizes", type=int, nargs="+", default=[1, 16, 64], help="envs stepped together")
    p.add_argument("--steps", type=int, default=50, help="control steps timed per batch size")
    p.add_argument("--repeats", type=int, default=3, help="timed runs per batch size; the best is reported")
    add_env_options(p)
    p.add_argument(
        "--warp-graph-mode",
        choices=("none", "jax", "warp"),
        default=None,
        help="the Warp engine's CUDA graph capture (MJX's GraphMode; default: MJX's choice for the device)",
    )
    p.add_argument(
        "--kernels",
        type=int,
        default=0,
        metavar="N",
        help="trace one rollout per batch size and print its N longest GPU kernels",
    )
    return p.parse_args(argv)


def make_rollout(env, batch: int, steps: int):
    """jit: (key) -> final obs, stepping ``batch`` envs ``steps`` control steps with random actions."""

    def rollout(key):
        k_reset, k_act = jax.random.split(key)
        state = jax.vmap(env.reset)(jax.random.split(k_reset, batch))
        actions = jax.random.uniform(k_act, (steps, batch, env.action_size), minval=-1.0, maxval=1.0)

        def body(s, a):
            return jax.vmap(env.step)(s, a), None

        state, _ = jax.lax.scan(body, state, actions)
        return state.obs["observation"]

    return jax.jit(rollout)


def main(argv=None) -> None:
    args = _parse(argv)
    cfg = env_config(args, task="push")
    from mjx_push.tasks.push import PushEnv

    env = PushEnv(cfg)
    if args.warp_graph_mode is not None:
        if env.backend != "warp":
            raise SystemExit("--warp-graph-mode needs --env.backend warp")
        env = env.with_engine(graph_mode=args.warp_graph_mode)
    dev = jax.devices()[0]
    print(f"python {platform.python_version()}  jax {jax.__version__}  mujoco {mujoco.__version__}")
    print(
        f"device: {dev.platform} {dev.device_kind}  ({jax.device_count()} device(s))  "
        f"XLA_FLAGS={os.environ.get('XLA_FLAGS', '')!r}"
    )
    print(
        f"backend={env.backend} dynamics={env.dynamics.name} timestep={env.timestep} s  n_substeps={env.n_substeps}  "
        f"control period={env.dt} s  "
        f"iterations={cfg.solver_iterations}  ls_iterations={cfg.ls_iterations}  steps={args.steps}"
        + (f"  warp graph mode={args.warp_graph_mode}" if args.warp_graph_mode else "")
    )
    print()
    print("| batch | compile (s) | control steps/s | physics steps/s | ms / control step |")
    print("| --- | --- | --- | --- | --- |")
    traces = []
    for batch in args.batch_sizes:
        fn = make_rollout(env, batch, args.steps)
        key = jax.random.PRNGKey(0)
        t0 = time.perf_counter()
        jax.block_until_ready(fn(key))
        compile_s = time.perf_counter() - t0
        best = float("inf")
        for r in range(args.repeats):
            t0 = time.perf_counter()
            out = jax.block_until_ready(fn(jax.random.PRNGKey(r + 1)))
            best = min(best, time.perf_counter() - t0)
        if not bool(jnp.all(jnp.isfinite(out))):
            print(f"warning: non-finite observations at batch {batch}")
        ctrl = batch * args.steps / best
        print(
            f"| {batch} | {compile_s:.1f} | {ctrl:,.0f} | {ctrl * env.n_substeps:,.0f} | "
            f"{1e3 * best / args.steps:.2f} |",
            flush=True,
        )
        if args.kernels:
            from mjx_push.tools.gpu_trace import traced

            traces.append((batch, traced(fn, jax.random.PRNGKey(99), top=args.kernels)[1]))
    for batch, stats in traces:
        print_kernels(batch, args.steps, stats)


def print_kernels(batch: int, steps: int, stats) -> None:
    """The kernel statistics of one traced rollout of ``steps`` control steps, per control step."""
    if stats is None:
        print(f"\nbatch {batch}: no GPU kernels in the trace")
        return
    print(
        f"\nbatch {batch}: {stats['kernels'] / steps:,.0f} GPU kernels per control step, "
        f"{1e3 * stats['kernel_s'] / steps:.2f} ms of kernel time per control step, GPU busy "
        f"{100 * stats['busy_fraction']:.0f} % of the traced call"
    )
    print("| kernel | ms per control step | share of kernel time |")
    print("| --- | --- | --- |")
    for name, ms in stats["top"]:
        print(f"| `{name}` | {ms / steps:.3f} | {100 * ms * 1e-3 / stats['kernel_s']:.0f} % |")


if __name__ == "__main__":
    main()
