"""Which OpenGL backend renders here: each candidate is tried in a child process, since
MuJoCo and PyOpenGL fix their GL platform once per process, so a failed try would poison
the next one in this process. The first that works is used in this process."""
from __future__ import annotations

import functools
import os
import subprocess
import sys

BACKENDS = ("egl", "osmesa", "glfw")      # headless first; glfw needs a display
PROBE_TIMEOUT_S = 60

# Makes a context and a MuJoCo render context on it, as rendering will; prints one line.
_PROBE = """
import sys
try:
    import mujoco
    ctx = mujoco.GLContext(8, 8)
    ctx.make_current()
    mujoco.MjrContext(mujoco.MjModel.from_xml_string('<mujoco/>'), 100)
    print('ok')
except BaseException as e:
    msg = (str(e).strip().splitlines() or [''])[0]
    print(f'{type(e).__name__}: {msg}'[:160])
"""


class NoGLBackend(RuntimeError):
    """No OpenGL backend works; str() is one line naming each backend tried and why not."""


def has_display(env=None) -> bool:
    env = os.environ if env is None else env
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


def candidates(env=None) -> tuple[str, ...]:
    """MUJOCO_GL when it names a backend (the user's choice), else every backend in order.
    MUJOCO_GL=disable (lunar_exp's default, for dm_control's import-time probe) is no choice."""
    env = os.environ if env is None else env
    chosen = env.get("MUJOCO_GL", "").strip().lower()
    return (chosen,) if chosen in BACKENDS else BACKENDS


def probe(backend: str, env=None) -> str | None:
    """None if `backend` renders, else why not (one short line)."""
    env = dict(os.environ if env is None else env)
    if backend == "glfw" and not has_display(env):
        return "no DISPLAY or WAYLAND_DISPLAY"
    env["MUJOCO_GL"] = backend
    try:
        out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                             text=True, timeout=PROBE_TIMEOUT_S).stdout.strip().splitlines()
    except subprocess.TimeoutExpired:
        return f"no answer in {PROBE_TIMEOUT_S} s"
    result = out[-1] if out else "the probe printed nothing"
    return None if result == "ok" else result


@functools.lru_cache(maxsize=1)
def select_backend() -> str:
    """The first backend of candidates() that renders; NoGLBackend otherwise."""
    tried = []
    for b in candidates():
        why = probe(b)
        if why is None:
            return b
        tried.append(f"{b} ({why})")
    raise NoGLBackend("no OpenGL backend renders here; tried " + ", ".join(tried) +
                      ". Install Mesa's EGL (Debian: libegl1 libgl1-mesa-dri) or OSMesa "
                      "(libosmesa6), or set MUJOCO_GL to a backend that works")


def context(backend: str, width: int, height: int):
    """An OpenGL context of `backend` for offscreen buffers up to width x height."""
    if backend == "egl":
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    elif backend == "glfw":
        from mujoco.glfw import GLContext
    else:
        raise ValueError(f"unknown OpenGL backend {backend!r}; known {BACKENDS}")
    return GLContext(width, height)
