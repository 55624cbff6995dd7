"""MuJoCo and Pinocchio models of the door-opening showcase: an XR4000-like base with a
PUMA 560 arm, and a door with a closer, a lever handle and a latch.

Modules: ``params`` (every number, with sources), ``mjcf_gen`` (writes ``mjcf/*.xml``),
``scene`` (randomisable scene builder), ``robot`` (named indices, commands, sensors,
cameras), ``kinematics`` (Pinocchio model, FK, Jacobians). See ``models/README.md``.
"""

import os

# Headless offscreen rendering by default. MuJoCo picks its OpenGL backend when it is
# first imported, so this must run before any ``import mujoco``; every module of this
# package imports mujoco only after this package's __init__ has run.
os.environ.setdefault("MUJOCO_GL", "egl")
