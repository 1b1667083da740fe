"""``mujoco.mjx``, imported without the lines it prints when the optional MuJoCo Warp backend is missing, and with
Warp's start-up banner and per-module load lines (info-level logs) kept off stdout where it is installed:
``from mjx_push.physics.quiet import mjx``."""

import contextlib
import io
import sys


def import_mjx_quietly():
    """``mujoco.mjx``, imported without its "Failed to import warp" lines; anything else it prints is passed on."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        import mujoco.mjx  # noqa: F401
    for line in out.getvalue().splitlines():
        if not line.startswith(("Failed to import warp:", "Failed to import mujoco_warp:")):
            print(line)
    warp = sys.modules.get("warp")
    if warp is not None and hasattr(warp, "LOG_WARNING"):
        warp.config.log_level = max(warp.config.log_level, warp.LOG_WARNING)
    return sys.modules["mujoco.mjx"]


mjx = import_mjx_quietly()
