"""ONNX files of a policy (``pip install -e '.[onnx]'``): jax2onnx converts a JAX function
``obs (B, obs_size) float32 -> action (B, A) float32`` (agents.host.policy passes its deterministic
policy: input normalisation, the actor MLP, tanh; parameters as constants) into a graph any ONNX
runtime runs without this package:

    import onnxruntime as ort
    sess = ort.InferenceSession("policy_s0.onnx")
    action = sess.run(["action"], {"obs": obs})[0]          # obs = [observation, desired_goal]

The file's metadata (``custom_metadata_map``) holds the format, the sizes, the agent config and the
EnvConfig it was exported with (agents.host.policy.export_onnx_policy writes them).
"""

from __future__ import annotations

import logging
import os

import jax
import jax.numpy as jnp
import numpy as np

from agents.errors import UsageError

FORMAT = "mjx-push-policy-onnx-v1"
INPUT, OUTPUT = "obs", "action"


def write_onnx(fn, obs_size: int, path: str, metadata: dict) -> None:
    """Convert ``fn`` (obs (B, obs_size) -> action (B, A)) and write it to ``path`` (atomically) with
    ``metadata`` (str -> str) and ``format``."""
    import jax2onnx

    # jax2onnx imports all its plugins on the first conversion; a few (dm_pix's) do not import under
    # JAX 0.10 and are skipped with a logged traceback that says nothing about this graph.
    plugin_log = logging.getLogger("jax2onnx.plugins.plugin_system")
    level = plugin_log.level
    plugin_log.setLevel(logging.ERROR)
    try:
        model = jax2onnx.to_onnx(fn, [("B", obs_size)], model_name="mjx_push_policy",
                                 input_names=[INPUT], output_names=[OUTPUT])
    finally:
        plugin_log.setLevel(level)
    for k, v in {"format": FORMAT, **metadata}.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = k, v
    tmp = f"{path}.tmp{os.getpid()}"
    try:
        with open(tmp, "wb") as f:
            f.write(model.SerializeToString())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def read_onnx(path: str):
    """(policy, metadata) of an exported ONNX policy: ``policy(obs (..., obs_size)) -> action (..., A)`` runs
    the file in onnxruntime on the CPU, called on numpy or JAX arrays, inside ``jax.jit`` too (through
    ``jax.pure_callback``, on the host). UsageError for a file that is not an exported mjx-push ONNX
    policy (another model, a file cut short)."""
    import json

    import onnxruntime as ort

    try:
        sess = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
    except Exception as e:  # onnxruntime raises its own pybind exception types (InvalidProtobuf, Fail, ...)
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise UsageError(f"{path} is not a readable ONNX file (cut short or damaged?): {first}") from None
    meta = sess.get_modelmeta().custom_metadata_map
    if meta.get("format") != FORMAT:
        raise UsageError(f"{path} is not an exported mjx-push ONNX policy (format {meta.get('format')!r})")
    obs_size, action_size = json.loads(meta["spec"])

    def run(obs):
        obs = np.asarray(obs, np.float32)
        out = sess.run([OUTPUT], {INPUT: obs.reshape(-1, obs_size)})[0]
        return out.reshape(obs.shape[:-1] + (action_size,)).astype(np.float32)

    def policy(obs):
        return jax.pure_callback(run, jax.ShapeDtypeStruct(tuple(obs.shape[:-1]) + (action_size,), jnp.float32), obs)

    return policy, meta
