"""Import ``mujoco.mjx`` without the lines it prints when the optional MuJoCo Warp backend is missing."""

import contextlib
import io


def import_mjx_quietly() -> None:
    """Import mujoco.mjx without its "Failed to import warp" lines; anything else it prints is passed on."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        import mujoco.mjx  # noqa: F401
    for line in out.getvalue().splitlines():
        if not line.startswith(("Failed to import warp:", "Failed to import mujoco_warp:")):
            print(line)
