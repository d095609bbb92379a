"""A LeRobot env plugin for the iCub grasping world: ``lerobot-eval --env.discover_packages_path=envs.lerobot_env
--env.type=gpayn_icub --env.object=004_sugar_box --env.grasp_generator=superquadric --policy.path=...``.

Importing the package registers the ``EnvConfig`` subclass ``gpayn_icub`` (``config``) and the Gymnasium id
``gpayn/ICubGraspLeRobot-v0`` (``env``); LeRobot's ``--env.discover_packages_path`` imports it (and its submodules)
before parsing the command line. See ``env`` for the observation contract.
"""

import gymnasium as gym

from envs.lerobot_env.config import GpaynICubEnv
from envs.lerobot_env.env import LEROBOT_ENV_ID, ICubLeRobotEnv, LeRobotEnvError, make_lerobot_env

if LEROBOT_ENV_ID not in gym.registry:
    # No max_episode_steps here: the entry point returns its own TimeLimit (``ICubLeRobotEnv``), outermost, so
    # LeRobot finds ``task_description`` on it; order enforcement would wrap it again.
    gym.register(id=LEROBOT_ENV_ID, entry_point="envs.lerobot_env.env:make_lerobot_env", order_enforce=False)

__all__ = ["LEROBOT_ENV_ID", "GpaynICubEnv", "ICubLeRobotEnv", "LeRobotEnvError", "make_lerobot_env"]
