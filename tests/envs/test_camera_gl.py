"""Offscreen rendering works whatever the import order: ``import mujoco`` before ``envs`` set ``MUJOCO_GL``."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

_RENDER = """
import mujoco  # first, before envs can set MUJOCO_GL
import numpy as np
import envs
from envs.objects import get_object
from envs.perception.camera import HeadCamera
from envs.scene import build_scene

model = build_scene(get_object("004_sugar_box"))
data = mujoco.MjData(model)
mujoco.mj_forward(model, data)
cam = HeadCamera(model)
image = cam.rgb(data)
depth = cam.depth(data)
cam.close()
assert image.shape == (480, 640, 3) and image.std() > 1.0, image.std()
assert np.isfinite(depth).all() and depth.min() > 0.0
print("rendered", image.mean())
"""


def _run(env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", _RENDER], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=120)


def test_renders_when_mujoco_is_imported_before_envs() -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY",
                                                            "WAYLAND_DISPLAY")}
    res = _run(env)
    if res.returncode != 0:
        control = _run({**env, "MUJOCO_GL": "egl", "PYOPENGL_PLATFORM": "egl"})
        if control.returncode != 0:
            pytest.skip(f"no EGL offscreen rendering on this machine: {control.stderr.strip()[-300:]}")
    assert res.returncode == 0, res.stderr[-2000:]
    assert "rendered" in res.stdout
