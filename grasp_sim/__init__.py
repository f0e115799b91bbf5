"""grasp_sim: a simulated testbed for vision-based grasping of novel objects.

Reproduces "Efficient grasping of novel objects through dimensionality reduction"
(Saxena-style grasp-point classification, PCA-driven feature selection, and a
Barrett WAM validation) in MuJoCo, headless.
"""

from __future__ import annotations

import ctypes.util
import os


def _choose_gl_backend() -> str:
    """Pick MuJoCo's headless GL backend: EGL where libEGL exists, else OSMesa."""
    if ctypes.util.find_library("EGL"):
        return "egl"
    return "osmesa"


# MuJoCo reads MUJOCO_GL when it is first imported, so this must run before any
# submodule imports mujoco. A user's own choice always wins.
if "MUJOCO_GL" not in os.environ:
    os.environ["MUJOCO_GL"] = _choose_gl_backend()
if os.environ["MUJOCO_GL"] in ("egl", "osmesa"):
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

VERSION = "0.1.0"  # what the CLI and dataset headers report
__version__ = VERSION  # the packaging convention
