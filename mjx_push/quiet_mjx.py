"""Import ``mujoco.mjx`` without the lines it prints when the optional MuJoCo Warp backend is missing."""

import contextlib
import io


def import_mjx_quietly() -> None:
    """Import mujoco.mjx (the modules that use it call this first) without the two lines it prints on
    every start when the optional MuJoCo Warp backend is not installed ("Failed to import warp: ...";
    the env uses MJX's JAX implementation, which needs neither). Anything else it prints is passed on."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        import mujoco.mjx  # noqa: F401
    for line in out.getvalue().splitlines():
        if not line.startswith(("Failed to import warp:", "Failed to import mujoco_warp:")):
            print(line)
