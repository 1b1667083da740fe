"""ONNX files of a policy (``pip install -e '.[onnx]'``): jax2onnx converts ``obs (B, obs_size) -> action
(B, A)``, float32, into a graph any ONNX runtime runs; the metadata holds format, sizes, agent and env config."""

from __future__ import annotations

import logging

import jax
import jax.numpy as jnp
import numpy as np

from agents.errors import UsageError

FORMAT = "mjx-push-policy-onnx-v1"
INPUT, OUTPUT = "obs", "action"


def onnx_bytes(fn, obs_size: int, metadata: dict) -> bytes:
    """``fn`` converted to a serialised ONNX model with ``metadata`` (str -> str) and ``format``."""
    import jax2onnx

    # a few of the plugins jax2onnx imports (dm_pix's) fail under JAX 0.10 with a traceback about nothing here
    plugin_log = logging.getLogger("jax2onnx.plugins.plugin_system")
    level = plugin_log.level
    plugin_log.setLevel(logging.ERROR)
    try:
        model = jax2onnx.to_onnx(
            fn, [("B", obs_size)], model_name="mjx_push_policy", input_names=[INPUT], output_names=[OUTPUT]
        )
    finally:
        plugin_log.setLevel(level)
    for k, v in {"format": FORMAT, **metadata}.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = k, v
    return model.SerializeToString()


def read_onnx(path: str):
    """(policy, metadata): ``policy(obs (..., obs_size)) -> action (..., A)`` runs the file in onnxruntime on the
    host, jittable (``jax.pure_callback``). UsageError for a file that is not an exported mjx-push ONNX policy."""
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
