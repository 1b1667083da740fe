"""Export the policy of a run's latest checkpoint to one small file: msgpack (``load_policy`` reads it back as a
jitted ``policy(obs) -> action``) or ONNX (any ONNX runtime; ``pip install -e '.[onnx]'``), with the env config.
A msgpack policy file in place of the run directory is converted to ONNX.

    mjx-push export runs/<run dir> --seed-index 0 --out policy.msgpack
    mjx-push export runs/<run dir> --format onnx              # <run dir>/policy_s0.onnx
    mjx-push export policy.msgpack --out policy.onnx          # the same policy as ONNX"""

from __future__ import annotations

import argparse
import os

from agents.errors import UsageError
from agents.host.policy import export_onnx_policy, export_policy, load_agent, policy_file_agent

FORMATS = ("msgpack", "onnx")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", help="a run directory, or a msgpack policy file to convert to ONNX")
    p.add_argument("--seed-index", type=int, default=0, help="which vmapped seed to export")
    p.add_argument(
        "--format",
        default=None,
        choices=FORMATS,
        help="msgpack (this package) or onnx (any ONNX runtime); default: onnx for an --out ending in .onnx or a "
        "policy file to convert, else msgpack",
    )
    p.add_argument("--out", default=None, help="output file (default <run dir>/policy_s<i>.<format>)")
    a = p.parse_args(argv)
    is_onnx_name = bool(a.out) and a.out.lower().endswith(".onnx")
    a.format = a.format or ("onnx" if is_onnx_name or os.path.isfile(a.run_dir) else "msgpack")
    if a.out and is_onnx_name != (a.format == "onnx"):
        raise UsageError(
            f"--out={a.out} is not allowed with --format={a.format}: readers tell an ONNX file by its "
            ".onnx name, so name an ONNX file *.onnx and only an ONNX file"
        )
    if a.format == "onnx":
        try:
            import jax2onnx  # noqa: F401  (asked before the checkpoint is read)
        except ImportError:
            raise UsageError("--format=onnx needs jax2onnx: pip install -e '.[onnx]'") from None
    if os.path.isfile(a.run_dir):
        if a.format != "onnx":
            raise UsageError(f"{a.run_dir} is a policy file: it converts to --format=onnx only")
        agent_cfg, state, env_cfg = policy_file_agent(a.run_dir)
        out = a.out or f"{os.path.splitext(a.run_dir)[0]}.onnx"
        export_onnx_policy(state, agent_cfg, out, env_cfg=env_cfg)
        print(f"wrote {out}")
        return
    cfg, agent_state, _ = load_agent(a.run_dir, a.seed_index)
    out = a.out or f"{a.run_dir}/policy_s{a.seed_index}.{a.format}"
    if a.format == "onnx":
        export_onnx_policy(agent_state, cfg.agent, out, a.seed_index, env_cfg=cfg.env)
    else:
        export_policy(agent_state, cfg.agent, out, a.seed_index, env_cfg=cfg.env)
    print(f"wrote {out}")
