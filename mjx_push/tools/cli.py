"""The env settings the env tools take on their command lines, spelled as the train command spells them
(``--env.n_substeps 20`` for ``env.n_substeps=20``), typed and checked by ``EnvConfig`` itself."""

from __future__ import annotations

import argparse
import dataclasses

from fieldcheck import base_type, declared
from mjx_push.config import EnvConfig

PHYSICS = ("dynamics", "backend", "timestep", "n_substeps", "solver_iterations", "ls_iterations")


def add_env_options(p: argparse.ArgumentParser, names=PHYSICS) -> None:
    """``--env.<name>`` for each EnvConfig field in ``names`` (default: the physics settings)."""
    hints, fields = declared(EnvConfig)
    for name in names:
        meta = fields[name].metadata
        p.add_argument(f"--env.{name}", dest=f"env_{name}", type=base_type(hints[name]), default=None,
                       choices=meta.get("choices"), help=f"EnvConfig.{name}: {meta['help']}")  # fmt: skip


def env_config(args: argparse.Namespace, **base) -> EnvConfig:
    """``EnvConfig(**base)`` with the ``--env.<name>`` options that were given."""
    given = {k[len("env_") :]: v for k, v in vars(args).items() if k.startswith("env_") and v is not None}
    return dataclasses.replace(EnvConfig(**base), **given)
