"""The OpenGL backend of offscreen rendering (docs/VIDEOS.md): the user's ``MUJOCO_GL``, else the first of EGL and
OSMesa that makes a context here, chosen once per process; ``RenderBackendError`` names each one tried and the fix."""

from __future__ import annotations

import os
import sys

GL_CANDIDATES = ("egl", "osmesa")
GL_FIX = (
    "install one: Debian/Ubuntu `apt-get install -y --no-install-recommends libegl1 libegl-mesa0` (EGL) "
    "or `apt-get install -y --no-install-recommends libosmesa6` (OSMesa); on an NVIDIA host the driver's "
    "EGL; or set MUJOCO_GL=glfw on a desktop with a display"
)
_PROBE = (
    "import mujoco\n"
    "r = mujoco.Renderer(mujoco.MjModel.from_xml_string('<mujoco/>'), 8, 8)\n"
    "r.render(); r.close(); print('ok')\n"
)


class RenderBackendError(RuntimeError):
    """No OpenGL backend can make an offscreen context on this host."""


def _platform_env(backend: str) -> dict:
    env = {"MUJOCO_GL": backend}
    if backend in ("egl", "osmesa"):
        env["PYOPENGL_PLATFORM"] = backend
    return env


def probe_backend(backend: str, timeout: float = 60.0, env: dict | None = None) -> str:
    """'' if ``backend`` makes and renders an offscreen context here, else a one-line reason. In a fresh
    interpreter: PyOpenGL binds its platform once per process, so a failed try would block the next one."""
    import subprocess

    full = dict(os.environ if env is None else env)
    full.update(_platform_env(backend))
    try:
        p = subprocess.run([sys.executable, "-c", _PROBE], env=full, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return f"no context after {timeout:.0f} s"
    if p.returncode == 0 and p.stdout.strip().endswith("ok"):
        return ""
    lines = [ln.strip() for ln in (p.stderr or p.stdout).splitlines() if ln.strip()]
    return lines[-1] if lines else f"exit code {p.returncode}"


def _use_backend(backend: str) -> None:
    """Point MuJoCo (and PyOpenGL, if it has not loaded yet) at ``backend`` in this process."""
    os.environ.update(_platform_env(backend))
    gl_context = sys.modules.get("mujoco.rendering.classic.gl_context")
    if gl_context is not None and backend in ("egl", "osmesa"):  # MuJoCo already picked a context class
        if backend == "egl":
            from mujoco.egl import GLContext
        else:
            from mujoco.osmesa import GLContext
        gl_context.GLContext = GLContext


_CHOSEN: str | None = None


def ensure_backend(candidates: tuple | None = None, probe=probe_backend) -> str:
    """The OpenGL backend, chosen once per process: the user's ``MUJOCO_GL`` alone if set, else the first of
    egl, osmesa that ``probe`` accepts. ``RenderBackendError`` names each one tried, its error, and the fix."""
    global _CHOSEN
    if _CHOSEN is not None and candidates is None:
        return _CHOSEN
    user = os.environ.get("MUJOCO_GL", "").lower().strip()
    if candidates is None:
        candidates = (user,) if user else GL_CANDIDATES
    tried = []
    for backend in candidates:
        why = probe(backend)
        if not why:
            _use_backend(backend)
            _CHOSEN = backend
            return backend
        tried.append(f"MUJOCO_GL={backend}: {why}")
    where = (
        "the MUJOCO_GL you set does not work" if user and tuple(candidates) == (user,) else "no OpenGL backend works"
    )
    raise RenderBackendError(f"cannot render offscreen, {where} ({'; '.join(tried)}); {GL_FIX}")
