"""Roll out one scripted demonstration and turn it into LeRobot frames plus one episode-metadata row."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from envs import ICubGraspEnv
from envs.demonstrator import ScriptedDemonstrator
from gpayn_data import features as F


@dataclass
class EpisodeRecord:
    """Frames ready for ``LeRobotDataset.add_frame`` and the episode's metadata row (stored in ``meta/episodes``)."""

    frames: list[dict]
    row: dict


def make_env(object_name: str, generator: str, *, images: bool, clip: bool,
             max_episode_steps: int = 2000) -> ICubGraspEnv:
    """The env of one ``CollectConfig.objects`` entry: a name, or a mesh file with its mass (``mesh_ref``)."""
    from gpayn_data.collect_config import split_object_ref

    ref, mass = split_object_ref(object_name)
    return ICubGraspEnv(object=ref, object_mass=mass, grasp_generator=generator,
                        obs_mode="vision" if clip else "state", include_images=images,
                        max_episode_steps=max_episode_steps)


def record_episode(env: ICubGraspEnv, demo: ScriptedDemonstrator, seed: int) -> EpisodeRecord:
    obs, reset_info = env.reset(seed=seed)
    demo.reset(env)
    images, clip = env.config.include_images, env.clip is not None
    steps: list[tuple] = []
    done = False
    info: dict = {}
    while not done:
        action = demo.act(obs)
        next_obs, reward, terminated, truncated, info = env.step(action)
        steps.append((obs, action, reward, terminated, truncated, info, next_obs))
        obs, done = next_obs, terminated or truncated
    success = bool(info["is_success"])
    grasp_pose = np.concatenate([reset_info["grasp_position"], reset_info["grasp_quaternion"]]).astype(np.float32)
    ret = float(sum(s[2] for s in steps))
    row = {
        "object": env.object.name, "grasp_generator": reset_info["grasp_generator"], "success": success,
        "cause": info["cause"], "length": len(steps), "seed": seed, "return": ret,
        "grasp_pose": grasp_pose.tolist(), "pregrasp_position": reset_info["pregrasp_position"].tolist(),
        "object_init_pose": reset_info["object_init_pose"].tolist(),
        "grasp_time_s": float(reset_info["grasp_time_s"]),
    }
    task = F.task_text(env.object.name)
    frames = []
    for o, a, r, term, trunc, inf, o2 in steps:
        frame = {
            F.STATE: F.state_vector(o),
            F.ENV_STATE: F.environment_state_vector(o),
            F.NEXT_STATE: F.state_vector(o2),
            F.NEXT_ENV_STATE: F.environment_state_vector(o2),
            F.ACTION: np.asarray(a, dtype=np.float32),
            F.REWARD: np.array([r], dtype=np.float32),
            F.DONE: np.array([bool(term)]),
            F.TRUNCATED: np.array([bool(trunc)]),
            F.SUCCESS: np.array([bool(inf["is_success"])]),
            F.OBJECT_Z: np.array([inf["object_z"]], dtype=np.float32),
            "task": task,
        }
        if images:
            frame[F.IMAGE] = o["image"]
        if clip:
            frame[F.CLIP] = o["flare"][-512:].astype(np.float32)
        frames.append(frame)
    return EpisodeRecord(frames, row)
