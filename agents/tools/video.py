"""Render deterministic episodes of a trained policy to an MP4 or GIF (docs/VIDEOS.md).

    mjx-push video runs/<run dir> --episodes 4 --out video.mp4          # latest checkpoint
    mjx-push video runs/<run dir> --episodes 4 --out video.gif          # GIF by extension
    mjx-push video runs/<run dir> --out video.mp4 --gif                 # both (video.gif too)
    mjx-push video --policy policy.msgpack --episodes 4 --out video.mp4 # an exported policy
    mjx-push video --policy policy_s0.onnx --out video.mp4              # or an ONNX one (mjx-push export)

Episodes run in one jitted scan on the JAX device; MuJoCo renders them offscreen, one tile each."""

from __future__ import annotations

import argparse
import dataclasses
import os

from agents.errors import UsageError
from agents.training.loop import policy_input
from mjx_push import gl
from mjx_push import render as _render
from mjx_push.config import BACKENDS


def episode_frames(env, policy, episodes: int, seed: int = 0):
    """[(qpos (T_i+1, nq), goals (T_i+1, 3))] of ``episodes`` deterministic episodes of ``policy(obs (N, obs_size))
    -> action (N, A)``; T_i is episode i's length, row 0 its reset state."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from mjx_push.rollout import rollout, select_slots

    def run(key):
        def record(state, action, nxt, live):
            after = select_slots(~live, state, nxt)  # an episode that had ended stays as it ended
            return env.render_state(after.data), after.obs["desired_goal"], ~live | nxt.terminated | nxt.truncated

        ep = rollout(env, lambda obs, _: policy(policy_input(obs)), episodes, key, record)
        start = jax.vmap(env.reset)(jax.random.split(key, episodes))
        qpos, goals, done = ep.records
        qpos = jnp.concatenate([env.render_state(start.data)[None], qpos])
        goals = jnp.concatenate([start.obs["desired_goal"][None], goals])
        return qpos, goals, done

    qpos, goals, done = jax.device_get(jax.jit(run)(jax.random.PRNGKey(seed)))
    out = []
    for i in range(episodes):
        ended = np.flatnonzero(done[:, i])
        length = int(ended[0]) + 1 if ended.size else env.episode_length
        out.append((np.asarray(qpos[: length + 1, i]), np.asarray(goals[: length + 1, i])))
    return out


def make_video(
    run_dir: str | None,
    out: str,
    episodes: int = 4,
    seed: int = 0,
    policy_path: str | None = None,
    seed_index: int = 0,
    cols: int | None = None,
    width: int = 320,
    height: int = 240,
    camera: str = "front",
    fps: int = 25,
    gif: bool = False,
    backend: str | None = None,
) -> list:
    """Render ``episodes`` episodes to ``out`` (.mp4 or .gif; with ``gif`` also a .gif beside it), stepped on
    ``backend`` (default: the engine the policy's or run's env config names)."""
    import math

    from mjx_push import make_env
    from mjx_push.render import render_tiled, write_video

    if policy_path:
        from agents.host.policy import resolve_policy

        env_cfg, env, loaded = resolve_policy(policy_path, run_dir, backend)
        policy = loaded.policy
    else:
        from agents.host.policy import checkpoint_policy

        env_cfg, policy = checkpoint_policy(run_dir, seed_index)
        env_cfg = dataclasses.replace(env_cfg, backend=backend or env_cfg.backend)
        env = None
    from mjx_push.tasks import check_renders

    try:
        check_renders(env_cfg.task)  # before anything compiles
    except ValueError as e:
        raise UsageError(str(e)) from None
    env = env or make_env(env_cfg)
    trajs = episode_frames(env, policy, episodes, seed)
    cols = cols or math.ceil(math.sqrt(episodes))
    frames = render_tiled(env, trajs, cols, width, height, camera)
    written = [write_video(frames, out, fps)]
    if gif and not out.lower().endswith(".gif"):
        written.append(write_video(frames, os.path.splitext(out)[0] + ".gif", fps))
    return written


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", nargs="?", default=None, help="run directory (its latest checkpoint)")
    p.add_argument(
        "--policy",
        default=None,
        help="an exported policy file (mjx-push export: .msgpack or .onnx) "
        "instead of a checkpoint; with run_dir, shown on the run's env",
    )
    p.add_argument("--episodes", type=int, default=4)
    p.add_argument("--seed", type=int, default=0, help="PRNG seed of the episodes")
    p.add_argument("--seed-index", type=int, default=0, help="which vmapped seed of the run to show")
    p.add_argument("--out", default="video.mp4", help="output file, .mp4 or .gif")
    p.add_argument("--gif", action="store_true", help="also write a GIF beside an MP4")
    p.add_argument("--cols", type=int, default=None, help="tiles per row (default ceil(sqrt(episodes)))")
    p.add_argument("--width", type=int, default=320, help="tile width, px")
    p.add_argument("--height", type=int, default=240, help="tile height, px")
    p.add_argument("--camera", default="front", choices=list(_render.CAMERAS))
    p.add_argument(
        "--env.backend",
        dest="backend",
        choices=BACKENDS,
        default=None,
        help="physics engine to step the episodes on (default: the one the env config names)",
    )
    p.add_argument(
        "--fps",
        type=int,
        default=25,
        help="frames per second, one frame per control step (real time: 1 / the env's control period, 3 fps for "
        "push's 0.32 s, 2 for slide's 0.5 s, 25 for the fast dynamics' 0.04 s)",
    )
    a = p.parse_args(argv)
    if a.run_dir is None and a.policy is None:
        p.error("give a run directory or --policy FILE")
    if a.episodes < 1:
        p.error(f"--episodes={a.episodes} is not allowed; it must be >= 1")
    if not a.out.lower().endswith((".mp4", ".gif")):
        p.error(f"--out={a.out} is not allowed; use a .mp4 or .gif file name")
    try:  # a host that cannot render says so now, not after the episodes compile
        gl.ensure_backend()
    except gl.RenderBackendError as e:
        raise UsageError(str(e)) from None
    written = make_video(
        a.run_dir,
        a.out,
        a.episodes,
        a.seed,
        a.policy,
        a.seed_index,
        a.cols,
        a.width,
        a.height,
        a.camera,
        a.fps,
        a.gif,
        a.backend,
    )
    print("wrote " + ", ".join(written))
