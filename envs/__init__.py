"""The simulated iCub grasping world: ``ICubGraspEnv`` registered as ``gpayn/ICubGrasp-v0``."""

import gymnasium as gym

from envs.icub_grasp_env import ACTION_SCALE, ICubGraspEnv
from envs.objects import PROXIES, get_object

ENV_ID = "gpayn/ICubGrasp-v0"

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="envs.icub_grasp_env:ICubGraspEnv")

__all__ = ["ACTION_SCALE", "ENV_ID", "PROXIES", "ICubGraspEnv", "get_object"]
