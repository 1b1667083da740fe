"""Policies as ONNX files (``pip install -e '.[onnx]'``): jax2onnx converts the deterministic policy of
``agents.host.policy.deterministic_policy`` (input normalisation, the actor MLP, tanh; parameters as
constants) into a graph ``obs (B, obs_size) float32 -> action (B, A) float32`` that any ONNX runtime
runs without this package:

    import onnxruntime as ort
    sess = ort.InferenceSession("policy_s0.onnx")
    action = sess.run(["action"], {"obs": obs})[0]          # obs = [observation, desired_goal]

The file's metadata (``custom_metadata_map``) holds the format, the sizes, the agent config and the
EnvConfig it was exported with.
"""

from __future__ import annotations

import dataclasses
import json
import logging

import jax
import jax.numpy as jnp
import numpy as np

from agents.algos import Spec
from agents.errors import UsageError
from agents.host.policy import LoadedPolicy, deterministic_policy, env_config_from_json, pick_seed, write_atomically

FORMAT = "mjx-push-policy-onnx-v1"
INPUT, OUTPUT = "obs", "action"


def export_onnx(agent_state, agent_cfg, path: str, seed_index: int | None = None, env_cfg=None) -> None:
    """Write the deterministic policy of ``agent_state`` (seed ``seed_index`` if it has a seed axis) as ONNX."""
    import jax2onnx

    state = pick_seed(agent_state, seed_index)
    spec = state.spec
    # jax2onnx imports all its plugins on the first conversion; a few (dm_pix's) do not import under
    # this JAX and are skipped with a logged traceback that says nothing about this graph.
    plugin_log = logging.getLogger("jax2onnx.plugins.plugin_system")
    level = plugin_log.level
    plugin_log.setLevel(logging.ERROR)
    try:
        model = jax2onnx.to_onnx(deterministic_policy(agent_cfg, state), [("B", spec.obs_size)],
                                 model_name="mjx_push_policy", input_names=[INPUT], output_names=[OUTPUT])
    finally:
        plugin_log.setLevel(level)
    meta = {"format": FORMAT, "spec": json.dumps(list(spec)), "agent": json.dumps(dataclasses.asdict(agent_cfg))}
    if env_cfg is not None:
        meta["env"] = json.dumps(dataclasses.asdict(env_cfg))
    for k, v in meta.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = k, v
    write_atomically(path, model.SerializeToString())


def onnx_session(path: str):
    """(onnxruntime.InferenceSession on the CPU, its custom metadata); UsageError for a file that is not
    an exported mjx-push ONNX policy (another model, a file cut short)."""
    import onnxruntime as ort

    try:
        sess = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
    except Exception as e:  # onnxruntime raises its own pybind exception types (InvalidProtobuf, Fail, ...)
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise UsageError(f"{path} is not a readable ONNX file (cut short or damaged?): {first}") from None
    meta = sess.get_modelmeta().custom_metadata_map
    if meta.get("format") != FORMAT:
        raise UsageError(f"{path} is not an exported mjx-push ONNX policy (format {meta.get('format')!r})")
    return sess, meta


def load_onnx_policy(path: str) -> LoadedPolicy:
    """A ``LoadedPolicy`` whose ``policy`` runs the file in onnxruntime: called on numpy or JAX arrays,
    inside ``jax.jit`` too (through ``jax.pure_callback``, on the host)."""
    sess, meta = onnx_session(path)
    spec = Spec(*json.loads(meta["spec"]))
    env_cfg = env_config_from_json(meta["env"]) if "env" in meta else None

    def run(obs):
        obs = np.asarray(obs, np.float32)
        out = sess.run([OUTPUT], {INPUT: obs.reshape(-1, spec.obs_size)})[0]
        return out.reshape(obs.shape[:-1] + (spec.action_size,)).astype(np.float32)

    def policy(obs):
        shape = jax.ShapeDtypeStruct(tuple(obs.shape[:-1]) + (spec.action_size,), jnp.float32)
        return jax.pure_callback(run, shape, obs)

    return LoadedPolicy(policy, spec, env_cfg, "onnx")
