"""Export the policy of a run's latest checkpoint to one small file; ``agents.host.policy.load_policy(path)``
returns a jitted deterministic ``policy(obs) -> action`` from it.

    python -m agents.export runs/<run dir> --seed-index 0 --out policy.msgpack
"""

from __future__ import annotations

import argparse

from agents.host.policy import export_policy, load_agent


def main(argv=None):
    from mjx_push import xla_flags

    xla_flags.configure()
    p = argparse.ArgumentParser(description="Export the policy of a run's latest checkpoint.")
    p.add_argument("run_dir")
    p.add_argument("--seed-index", type=int, default=0, help="which vmapped seed to export")
    p.add_argument("--out", default=None, help="output file (default <run dir>/policy_s<i>.msgpack)")
    a = p.parse_args(argv)
    cfg, agent_state, _ = load_agent(a.run_dir, a.seed_index)
    out = a.out or f"{a.run_dir}/policy_s{a.seed_index}.msgpack"
    export_policy(agent_state, cfg.agent, out, a.seed_index)
    print(f"wrote {out}")
