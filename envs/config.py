"""``EnvConfig``: constructor options of ``ICubGraspEnv``, defaults = the paper's settings."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from envs import constants as C
from envs.errors import InvalidChoiceError
from envs.observation import OBS_MODES


@dataclass
class EnvConfig:
    object: str = "004_sugar_box"
    """Object name (``envs.objects.object_names()``: the proxies and the real meshes such as ``004_sugar_box_mesh``)
    or the path of a mesh file (OBJ/GLB/GLTF/STL/PLY, metres; ``object_mass`` then required)."""
    object_mass: float | None = None
    """Mass [kg] of a mesh-file object; with a named object it replaces the object's mass."""
    grasp_generator: str = "true_pose"
    """Registered grasp generator that gives the episode's grasp pose."""
    obs_mode: Literal["state", "proprio", "vision"] = "state"
    """Which policy observation the env is for (``envs.observation``): ``state`` (42-d Markov state) and ``proprio``
    (the paper's 23 non-visual inputs) never render and return the same Dict; ``vision`` adds the 2560-d CLIP+Flare
    feature of the head camera."""
    include_images: bool = False
    """Also return the raw head RGB image (``image``, 480x640x3 uint8); renders in any mode."""
    max_episode_steps: int = C.MAX_EPISODE_STEPS
    """Episode cap [env steps]; reaching it truncates the episode."""
    clip_weights: str | None = None
    """Local CLIP weights file; else ``GPAYN_CLIP_WEIGHTS``, else the open_clip download, else random init."""
    clip_device: str = "cpu"
    encode_clip: bool = True
    """Vision mode: encode CLIP inside the env. False returns the head image (``image``) instead of ``flare``, so a
    vector of envs can encode all images in one batched forward on the training device (``envs.vector``)."""
    rotation: bool = True
    """The policy commands wrist rotation (action dims 3-5, the paper's 15-D action). False: a 12-D action without
    them, rotation deltas fixed at 0 as in every scripted demonstration (not the paper's; ``docs/learning.md``)."""
    reward: str = "paper"
    """``paper``: -1 on every non-success end, IK failure included; ``reference``: IK failure ends with the shaped
    reward and no penalty, as the reference code (``envs.reward.REWARD_VARIANTS``)."""
    max_reset_attempts: int = 20
    """Object poses tried at reset before the episode is given up as ``no_reachable_grasp`` (it then ends at its
    first step, truncated, without reward; see ``ICubGraspEnv.reset``)."""

    def __post_init__(self) -> None:
        from envs.grasping import available_generators
        from envs.objects import check_object

        check_object(self.object, self.object_mass)
        if self.obs_mode not in OBS_MODES:
            raise InvalidChoiceError("observation mode", self.obs_mode, OBS_MODES)
        if self.grasp_generator not in available_generators():
            raise InvalidChoiceError("grasp generator", self.grasp_generator, available_generators())
        from envs.reward import REWARD_VARIANTS

        if self.reward not in REWARD_VARIANTS:
            raise InvalidChoiceError("reward variant", self.reward, REWARD_VARIANTS)
        if self.max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be >= 1, got {self.max_episode_steps}")
