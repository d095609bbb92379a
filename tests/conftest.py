"""Shared fixtures. Offscreen rendering goes through EGL; reference data in ../shared is optional."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

if os.environ.get("PYTEST_XDIST_WORKER"):  # one torch thread per test worker: the workers already fill the cores
    os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
# Slow checks run in a reduced form by default (CI); GPAYN_FULL=1 runs them at full size.
os.environ.setdefault("GPAYN_REDUCED", "0" if os.environ.get("GPAYN_FULL") == "1" else "1")

SHARED_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
YCB_MESHES = SHARED_DATA / "ycb_meshes"


@pytest.fixture(scope="session")
def ycb_mesh_dir() -> Path:
    if not YCB_MESHES.is_dir():
        pytest.skip("reference YCB meshes (../shared/data/ycb_meshes) not present")
    return YCB_MESHES


@pytest.fixture(scope="session")
def sugar_env():
    from envs import ICubGraspEnv

    env = ICubGraspEnv(object="004_sugar_box")
    yield env
    env.close()
