"""Test-wide settings."""

import os

# Headless offscreen rendering (CI installs OSMesa); a developer's own choice wins.
os.environ.setdefault("MUJOCO_GL", "osmesa")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])
