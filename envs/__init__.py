"""The simulated iCub grasping world: ``ICubGraspEnv`` registered as ``gpayn/ICubGrasp-v0``."""

import os

# Offscreen rendering on headless machines: MuJoCo reads MUJOCO_GL when it is first imported. When it was imported
# before this package, ``envs.perception.camera.ensure_offscreen_gl`` switches its renderer to EGL instead.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import gymnasium as gym  # noqa: E402

from envs.icub_grasp_env import ACTION_SCALE, ICubGraspEnv  # noqa: E402
from envs.objects import PROXIES, get_object  # noqa: E402

ENV_ID = "gpayn/ICubGrasp-v0"

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="envs.icub_grasp_env:ICubGraspEnv")

__all__ = ["ACTION_SCALE", "ENV_ID", "PROXIES", "ICubGraspEnv", "get_object"]
