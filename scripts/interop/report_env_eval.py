"""Run an exported ONNX policy (``mjx-push export <run> --format onnx``) in the report's own env,
panda_mujoco_gym's ``FrankaPushSparse-v0`` (``--env-id FrankaSlideSparse-v0`` or ``FrankaPickAndPlaceSparse-v0``
for a slide or pick-and-place policy), in that env's pinned environment (no mjx_push import):

    PYTHONPATH=<panda_mujoco_gym checkout> python scripts/interop/report_env_eval.py policy.onnx --episodes 200

Deterministic episodes; an episode succeeds if ``info["is_success"]`` is true at some step (the
env ends it there, as ours does). The policy's input is [observation, desired_goal], as in
mjx_push. An onnxruntime older than the file's IR version can read a copy relabelled to IR 9 /
opset 20 (``--relabel``; the graph's operators are the same there). Prints one JSON line.
"""

import argparse
import json
import os
import platform
import tempfile

import gymnasium as gym
import numpy as np
import onnxruntime as ort


def session(path: str, relabel: bool):
    if relabel:
        import onnx

        m = onnx.load(path)
        m.ir_version = 9
        for o in m.opset_import:
            if o.domain in ("", "ai.onnx"):
                o.version = min(o.version, 20)
        path = os.path.join(tempfile.mkdtemp(), "policy_ir9.onnx")
        onnx.save(m, path)
    return ort.InferenceSession(path, providers=["CPUExecutionProvider"])


def onnx_policy(path: str, relabel: bool = False):
    """The exported policy at ``path`` as ``act(obs) -> action``: deterministic, its input [observation,
    desired_goal] of the env's goal dict."""
    sess = session(path, relabel)

    def act(obs):
        x = np.concatenate([obs["observation"], obs["desired_goal"]]).astype(np.float32)[None]
        return sess.run(["action"], {"obs": x})[0][0]

    return act


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("policy")
    p.add_argument("--env-id", default="FrankaPushSparse-v0")
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--relabel", action="store_true", help="read a copy relabelled to ONNX IR 9 / opset 20")
    a = p.parse_args(argv)
    import panda_mujoco_gym  # noqa: F401  (registers the env ids)

    act = onnx_policy(a.policy, a.relabel)
    env = gym.make(a.env_id)
    wins, lengths = 0, []
    for i in range(a.episodes):
        obs, info = env.reset(seed=a.seed + i)
        success, t = False, 0
        while True:
            obs, _, term, trunc, info = env.step(act(obs))
            t += 1
            success |= bool(info["is_success"])
            if term or trunc:
                break
        wins += success
        lengths.append(t)
    import mujoco

    print(
        json.dumps(
            {
                "env_id": a.env_id,
                "policy": a.policy,
                "episodes": a.episodes,
                "seed": a.seed,
                "success": wins / a.episodes,
                "mean_length": float(np.mean(lengths)),
                "mujoco": mujoco.__version__,
                "gymnasium": gym.__version__,
                "python": platform.python_version(),
            }
        )
    )


if __name__ == "__main__":
    main()
