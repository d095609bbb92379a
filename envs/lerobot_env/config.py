"""``--env.type=gpayn_icub``: the iCub grasping world as a LeRobot ``EnvConfig`` (LeRobot 0.4.4's plugin contract).

``make_env`` (``lerobot.envs.factory``) makes ``gym.make(cfg.gym_id, **cfg.gym_kwargs)``; ``features`` (what the env
returns, by its own keys) and ``features_map`` (env key -> policy key) tell ``make_policy`` what the policy sees: the
keys map onto the names our datasets use, so a policy trained on a gpayn dataset by stock ``lerobot-train`` takes
this env's observations as they are (``agent_pos`` -> ``observation.state``, ``environment_state`` ->
``observation.environment_state``, ``pixels/head`` -> ``observation.images.head``).

The options are checked here, when LeRobot's parser builds the config, so a bad ``--env.object`` fails before any
policy is loaded, with the one-line message of the env's own check.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_IMAGES, OBS_STATE

from envs import constants as C
from envs.errors import GpaynError
from envs.lerobot_env.env import CAMERA, LEROBOT_ENV_ID, OBS_TYPES, LeRobotEnvError
from envs.observation import ROBOT_FIELDS, WORLD_FIELDS

CONTROL_FPS = round(1 / (C.TIMESTEP * C.N_SUBSTEPS))
"""Env steps per second (40): the fps of our datasets."""


@EnvConfig.register_subclass("gpayn_icub")
@dataclass
class GpaynICubEnv(EnvConfig):
    task: str | None = LEROBOT_ENV_ID.split("/")[1]
    fps: int = CONTROL_FPS
    object: str = "004_sugar_box"
    """Object name (``envs.objects.object_names()``) or a mesh file path (then ``object_mass`` is required)."""
    object_mass: float | None = None
    """Mass [kg] of a mesh-file object."""
    grasp_generator: str = "superquadric"
    """Grasp generator giving each episode's grasp pose (``superquadric``, ``true_pose``, ``vgn``)."""
    obs_type: str = "state"
    """``state`` (``observation.state`` + ``observation.environment_state``) or ``pixels_state`` (plus the head
    camera, ``observation.images.head``, 480x640 RGB)."""
    episode_length: int = C.MAX_EPISODE_STEPS
    """Episode cap [env steps]; use the ``--max-episode-steps`` the dataset was collected with."""
    rotation: bool = True
    """The policy sets the wrist rotation deltas (15-D action); False: the 12-D action without them."""
    reward: str = "paper"
    """Reward variant (``envs.reward.REWARD_VARIANTS``)."""
    render_mode: str = "rgb_array"
    """``env.render()`` (the evaluation videos): the side camera, 480x640."""
    videos: bool = True
    """False: ``render()`` returns a blank frame instead of rendering the side camera. ``lerobot-eval`` renders its
    first 10 episodes whatever it is asked (hard-coded in LeRobot 0.4.4), ~0.25-0.45 s a frame on a CPU; a
    state-only evaluation needs no pictures (``gpayn_policies.bc_baselines`` turns them off)."""
    episode_log: str | None = None
    """A JSONL file the env appends one line to per finished episode: the seed it was reset with, its length,
    return, success and cause. LeRobot's ``eval_info.json`` keeps only each episode's rewards and success."""
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_options(self)
        n_action = C.ACTION_DIM - (0 if self.rotation else 3)
        self.features = {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(n_action,)),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(sum(f.size for f in ROBOT_FIELDS),)),
            "environment_state": PolicyFeature(type=FeatureType.ENV, shape=(sum(f.size for f in WORLD_FIELDS),)),
        }
        self.features_map = {ACTION: ACTION, "agent_pos": OBS_STATE, "environment_state": OBS_ENV_STATE}
        if self.obs_type == "pixels_state":
            key = f"pixels/{CAMERA}"
            self.features[key] = PolicyFeature(type=FeatureType.VISUAL, shape=(C.CAMERA_HEIGHT, C.CAMERA_WIDTH, 3))
            self.features_map[key] = f"{OBS_IMAGES}.{CAMERA}"

    @property
    def package_name(self) -> str:
        return "envs.lerobot_env"

    @property
    def gym_id(self) -> str:
        return LEROBOT_ENV_ID

    @property
    def gym_kwargs(self) -> dict:
        return {"object": self.object, "object_mass": self.object_mass, "grasp_generator": self.grasp_generator,
                "obs_type": self.obs_type, "episode_length": self.episode_length, "render_mode": self.render_mode,
                "rotation": self.rotation, "reward": self.reward, "videos": self.videos,
                "episode_log": self.episode_log}


def check_options(cfg: GpaynICubEnv) -> None:
    """Every option the env would refuse, refused now with its one-line message (a ``LeRobotEnvError``)."""
    from envs.grasping import available_generators
    from envs.objects import check_object
    from envs.reward import REWARD_VARIANTS

    if cfg.task != LEROBOT_ENV_ID.split("/")[1]:
        raise LeRobotEnvError(f"gpayn_icub has one task, {LEROBOT_ENV_ID.split('/')[1]!r}, not {cfg.task!r}")
    if cfg.obs_type not in OBS_TYPES:
        raise LeRobotEnvError(f"unknown obs_type {cfg.obs_type!r}; valid choices: {', '.join(OBS_TYPES)}")
    if cfg.grasp_generator not in available_generators():
        raise LeRobotEnvError(f"unknown grasp_generator {cfg.grasp_generator!r}; valid choices: "
                              f"{', '.join(available_generators())}")
    if cfg.reward not in REWARD_VARIANTS:
        raise LeRobotEnvError(f"unknown reward {cfg.reward!r}; valid choices: {', '.join(REWARD_VARIANTS)}")
    if cfg.episode_length < 1:
        raise LeRobotEnvError(f"episode_length must be >= 1, got {cfg.episode_length}")
    if cfg.render_mode != "rgb_array":
        raise LeRobotEnvError(f"render_mode must be 'rgb_array', got {cfg.render_mode!r}")
    try:
        check_object(cfg.object, cfg.object_mass)
    except GpaynError as exc:
        raise LeRobotEnvError(" ".join(str(exc).split())) from None
