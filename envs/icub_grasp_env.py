"""``ICubGraspEnv``: the iCub right hand grasping one YCB object on a table, as a Gymnasium environment.

Action (15, [-1, 1]): Cartesian delta of the end-effector target (+-2 mm, +-0.01 rad per step, accumulated; IK maps
it to torso pitch/yaw and the 7 arm joints) and 9 finger deltas relative to the *measured* actuator positions
(+-0.2, pinky +-0.4). One step = 5 x 5 ms physics steps (40 Hz). Reset places the object at a random pose, asks the
grasp generator for a grasp pose and moves the hand, through a hidden sequence (IK to the 10 cm pre-grasp, 50-step
minimum-jerk move, 50 x 1 mm approach), to the 5 cm pre-grasp pose with the fingers open (spec 2.7); that sequence
is ``envs.episode_start``, this module the Gymnasium env around it.
"""

from __future__ import annotations

import logging
import math
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from envs import constants as C
from envs.config import EnvConfig
from envs.episode_start import EpisodeStart, attempt_start, give_up_start
from envs.errors import GpaynError
from envs.grasping import GraspProposal, make_generator
from envs.ik import ArmIK
from envs.objects import resolve_object
from envs.observation import observation_spec
from envs.perception.camera import HeadCamera
from envs.reward import NO_GRASP_CAUSE, StepOutcome, is_goal, shaped_reward, step_outcome
from envs.robot.hand import HAND_ACTUATOR_SPECS, hand_joint_qpos
from envs.rotations import (
    matrix_to_quat,
    matrix_to_rot6d,
    matrix_to_rotvec,
    matrix_to_ypr,
    ypr_to_matrix,
)
from envs.scene import build_scene

log = logging.getLogger(__name__)

_INSTABILITY_WARNINGS = [int(w) for w in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
                                           mujoco.mjtWarning.mjWARN_BADQPOS)]


def _action_scale() -> np.ndarray:
    fingers = [C.MAX_DELTA_FINGER * (2.0 if "pinky" in n else 1.0) for n in C.HAND_ACTUATORS]
    return np.array([C.MAX_DELTA_POS] * 3 + [C.MAX_DELTA_ROT] * 3 + fingers)


ACTION_SCALE = _action_scale()
"""Policy action [-1, 1] times this = physical delta [m, rad, actuator units]."""

ROTATION_DIMS = (3, 4, 5)


def active_action_dims(rotation: bool = True) -> np.ndarray:
    """Indices of the full action that a policy sets: all 15, or without the wrist rotation deltas."""
    return np.array([i for i in range(C.ACTION_DIM) if rotation or i not in ROTATION_DIMS])


class ICubGraspEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": int(1 / (C.TIMESTEP * C.N_SUBSTEPS))}
    one_pass_render = True
    """The generators' depth image and object mask come from one render pass; False: a depth pass and a
    segmentation pass (the old path, the same arrays)."""
    reuse_check_ik = True
    """The reset IK to the 10 cm pre-grasp reuses the generator's reachability solve of that pose when it ran one
    (``GraspScene.reset_ik``; the same result); False solves it again (the old path, for comparisons)."""

    def __init__(self, object: str = "004_sugar_box", grasp_generator: str = "true_pose", obs_mode: str = "state",
                 include_images: bool = False, render_mode: str | None = None, seed: int | None = None,
                 max_episode_steps: int = C.MAX_EPISODE_STEPS, clip_weights: str | None = None,
                 clip_device: str = "cpu", reward: str = "paper", encode_clip: bool = True,
                 rotation: bool = True, object_mass: float | None = None) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"unknown render_mode {render_mode!r}; valid choices: None, 'rgb_array'")
        self.config = EnvConfig(object=object, object_mass=object_mass, grasp_generator=grasp_generator,
                                obs_mode=obs_mode,  # type: ignore[arg-type]
                                include_images=include_images, max_episode_steps=max_episode_steps,
                                clip_weights=clip_weights, clip_device=clip_device,
                                reward=reward, encode_clip=encode_clip, rotation=rotation)
        self.render_mode = render_mode
        self.object = resolve_object(object, object_mass)
        self.model = build_scene(self.object)
        self.data = mujoco.MjData(self.model)
        self.ik = ArmIK()
        self.generator = make_generator(grasp_generator)
        self._index_model()
        self.camera = HeadCamera(self.model)
        self._viewer_camera: HeadCamera | None = None
        self.clip = None
        self.flare = None
        if obs_mode == "vision" and encode_clip:
            from envs.perception.clip_flare import ClipEncoder, FlareStack

            self.clip = ClipEncoder(clip_weights, clip_device)
            self.flare = FlareStack()
        self.action_dims = active_action_dims(rotation)
        """The dims of the full 15-D action the policy sets (all of them unless ``rotation=False``)."""
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(len(self.action_dims),), dtype=np.float32)
        self.observation_space = self._make_observation_space()
        self.proposal: GraspProposal | None = None
        self._no_grasp = False
        self._seed = seed
        self.steps = 0

    # --- model bookkeeping ---------------------------------------------------------------------------------------
    def _index_model(self) -> None:
        m = self.model
        self._ik_qadr = np.array([m.joint(j).qposadr[0] for j in C.IK_JOINTS])
        self._ik_act = np.array([m.actuator(j).id for j in C.IK_JOINTS])
        self._hand_act = np.array([m.actuator(a).id for a in C.HAND_ACTUATORS])
        self._hand_lo = m.actuator_ctrlrange[self._hand_act, 0].copy()
        self._hand_hi = m.actuator_ctrlrange[self._hand_act, 1].copy()
        self._obj_qadr = m.joint(f"{self.object.name}_joint").qposadr[0]
        self._obj_vadr = m.joint(f"{self.object.name}_joint").dofadr[0]
        self._obj_body = m.body(self.object.name).id
        self._site = m.site(C.EEF_SITE).id
        self._is_object_geom = m.geom_bodyid == self._obj_body
        # finger index of a (fingertip, object geom) contact pair in either order, -1 for any other pair
        self._pair_finger = np.full((m.ngeom, m.ngeom), -1, dtype=np.int64)
        for i, g in enumerate(C.FINGERTIP_GEOMS):
            tip = m.geom(g).id
            self._pair_finger[tip, self._is_object_geom] = i
            self._pair_finger[self._is_object_geom, tip] = i
        self._init_qpos = self._initial_qpos()
        self._init_ctrl = np.zeros(m.nu)
        for name, value in C.INITIAL_QPOS.items():
            self._init_ctrl[m.actuator(name).id] = value
        self._init_ctrl[self._hand_act] = C.HAND_INITIAL_CTRL
        self._arm_q0 = self._init_qpos[self._ik_qadr].copy()

    def _initial_qpos(self) -> np.ndarray:
        m = self.model
        q = m.qpos0.copy()
        for name, value in C.INITIAL_QPOS.items():
            q[m.joint(name).qposadr[0]] = value
        hand = hand_joint_qpos(dict(zip(HAND_ACTUATOR_SPECS, C.HAND_INITIAL_CTRL, strict=True)))
        for joint, value in hand.items():
            q[m.joint(joint).qposadr[0]] = value
        return q

    def _make_observation_space(self) -> gym.spaces.Dict:
        cfg = self.config
        if cfg.obs_mode == "vision" and not cfg.encode_clip:  # the head image goes out; CLIP runs batched outside
            return observation_spec("proprio").dict_space(include_images=True)
        return observation_spec(cfg.obs_mode).dict_space(include_images=cfg.include_images)

    # --- measured quantities ------------------------------------------------------------------------------------
    @property
    def object_pos(self) -> np.ndarray:
        return self.data.qpos[self._obj_qadr:self._obj_qadr + 3].copy()

    @property
    def object_quat(self) -> np.ndarray:
        return self.data.qpos[self._obj_qadr + 3:self._obj_qadr + 7].copy()

    def eef_pose(self) -> tuple[np.ndarray, np.ndarray]:
        return self.data.site_xpos[self._site].copy(), self.data.site_xmat[self._site].reshape(3, 3).copy()

    def hand_positions(self) -> np.ndarray:
        """Actuator-space positions of the 9 hand actuators (joint angle or tendon length)."""
        return self.data.actuator_length[self._hand_act].copy()

    def target_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position [m], yaw/pitch/roll [rad]) of the accumulated Cartesian target the IK tracks (copies)."""
        return self._target_pos.copy(), self._target_ypr.copy()

    def touch(self) -> np.ndarray:
        """Binary fingertip-object contact per finger (thumb, index, middle, ring, little)."""
        out = np.zeros(len(C.FINGERS), dtype=np.float32)
        if self.data.ncon:
            g = self.data.contact.geom
            f = self._pair_finger[g[:, 0], g[:, 1]]
            out[f[f >= 0]] = 1.0
        return out

    def _hand_axis_distance(self) -> float:
        """Distance of the object centre estimate from the hand's z axis (the reward's shaping term)."""
        rot = self.data.site_xmat[self._site].reshape(3, 3)
        local = rot[:, :2].T @ (self._object_center - self.data.site_xpos[self._site])
        return math.hypot(local[0], local[1])

    # --- control ----------------------------------------------------------------------------------------------------
    def _apply(self, delta: np.ndarray) -> bool:
        """Apply a physical delta (15,), simulate one env step; returns True if the IK failed."""
        ik_failed = False
        self._ik_fallback = False
        if np.any(delta[:6] != 0.0):
            self._target_pos += delta[:3]
            self._target_ypr += delta[3:6]
            res = self.ik.solve(self._target_pos, ypr_to_matrix(self._target_ypr))
            ik_failed = not res.success
            self._ik_fallback = res.fallback
            if not ik_failed:
                self.data.ctrl[self._ik_act] = res.qpos
        target = self.data.actuator_length[self._hand_act] + delta[6:]
        self.data.ctrl[self._hand_act] = np.minimum(np.maximum(target, self._hand_lo), self._hand_hi)
        self._prev_object_z = self.data.qpos[self._obj_qadr + 2]
        before = self._instability_count()
        mujoco.mj_step(self.model, self.data, nstep=C.N_SUBSTEPS)
        # MuJoCo resets the whole state when the simulation diverges; such a step must not count as an outcome.
        self._unstable = self._instability_count() != before
        return ik_failed

    def _instability_count(self) -> int:
        return int(self.data.warning.number[_INSTABILITY_WARNINGS].sum())

    def _update_contacts(self) -> tuple[np.ndarray, int, int, float, float]:
        touch = self.touch()
        n = int(touch.sum())
        prev_n, self._n_contacts = self._n_contacts, n
        if n >= 2:
            self._touched_2 = True
        dist = self._hand_axis_distance()
        prev_dist, self._dist = self._dist, dist
        return touch, n, prev_n, dist, prev_dist

    def _outcome(self, ik_failed: bool) -> tuple[StepOutcome, np.ndarray]:
        touch, n, prev_n, dist, prev_dist = self._update_contacts()
        if self._unstable:
            log.warning("simulation diverged (MuJoCo reset its state); episode truncated with cause sim_unstable")
            return StepOutcome(0.0, False, True, "sim_unstable"), touch
        z = float(self.data.qpos[self._obj_qadr + 2])
        goal = is_goal(z, self._lift_target_z, n)
        shaped = shaped_reward(n_contacts=n, prev_n_contacts=prev_n, dz=z - self._prev_object_z,
                               touched_2_before=self._touched_2, dist=dist, prev_dist=prev_dist, goal=goal)
        out = step_outcome(steps=self.steps, object_z=z, lift_target_z=self._lift_target_z, ik_failed=ik_failed,
                           max_steps=self.config.max_episode_steps, shaped=shaped, n_contacts=n,
                           variant=self.config.reward)
        return out, touch

    # --- observation -----------------------------------------------------------------------------------------------
    def _observation(self, touch: np.ndarray, first: bool = False) -> dict[str, np.ndarray]:
        """The record (``envs.observation``): hand and object from the same kinematics pass (``xpos``/``xmat`` of
        the state the last ``mj_forward`` or substep started from), so their relative pose is consistent."""
        d = self.data
        hand_pos = d.site_xpos[self._site]
        hand_rot = d.site_xmat[self._site].reshape(3, 3)
        cartesian = np.empty(6, np.float32)
        cartesian[:3] = hand_pos
        cartesian[3:] = matrix_to_ypr(hand_rot)
        ik_target = np.empty(6, np.float32)
        ik_target[:3] = self._target_pos - hand_pos
        ik_target[3:] = matrix_to_rotvec(ypr_to_matrix(self._target_ypr) @ hand_rot.T)
        obj_pos = d.xpos[self._obj_body]
        obj_rot = d.xmat[self._obj_body].reshape(3, 3)
        object_pose = np.empty(9, np.float32)
        object_pose[:3] = hand_rot.T @ (obj_pos - hand_pos)
        object_pose[3:] = matrix_to_rot6d(hand_rot.T @ obj_rot)
        obs = {
            "joints": d.actuator_length[self._hand_act].astype(np.float32),
            "cartesian": cartesian,
            "touch": touch,
            "hand_rotation": matrix_to_rot6d(hand_rot).astype(np.float32),
            "ik_target": ik_target,
            "object_center": self._object_center_f32.copy(),
            "object_pose": object_pose,
            "object_height": np.array([obj_pos[2] - C.TABLE_TOP_Z], np.float32),
        }
        include_image = self.config.include_images or (self.config.obs_mode == "vision" and self.clip is None)
        if self.clip is not None or include_image:
            image = self.camera.rgb(self.data)
            if self.clip is not None:
                f = self.clip.encode(image)[0]
                obs["flare"] = self.flare.reset(f) if first else self.flare.push(f)
            if include_image:
                obs["image"] = image
        return obs

    # --- gymnasium API ----------------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self.start_episode(self.episode_seed(seed))
        return self.first_observation()

    def episode_seed(self, seed: int | None) -> int | None:
        """The seed the next episode starts from: ``seed``, or the constructor's seed on the first reset."""
        if seed is None and self._seed is not None:
            seed, self._seed = self._seed, None
        return seed

    def start_episode(self, seed: int | None) -> None:
        """The costly part of ``reset`` (object pose, grasp generator, approach): it leaves the state that
        ``episode_start`` captures, a function of ``seed`` (or, without one, of ``np_random``'s state) alone."""
        super().reset(seed=seed)
        self._no_grasp = False
        for attempt in range(1, self.config.max_reset_attempts + 1):
            if self._try_reset():
                break
            log.debug("reset attempt %d found no reachable grasp; resampling the object pose", attempt)
        else:
            give_up_start(self, seed)
        self.steps = 0

    def first_observation(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """The observation and info ``reset`` returns, from the state ``start_episode`` left."""
        touch = self.touch()
        p = self.proposal
        info = {
            "grasp_generator": p.generator, "grasp_position": p.position.copy(),
            "grasp_quaternion": matrix_to_quat(p.rotation), "pregrasp_position": p.pregrasp_position(),
            "object_center": p.object_center.copy(), "object_init_pose": self._object_init_pose.copy(),
            "grasp_score": p.score, "grasp_time_s": p.elapsed_s, "grasp_found": not self._no_grasp,
        }
        return self._observation(touch, first=True), info

    def episode_start(self) -> EpisodeStart:
        """What ``start_episode`` left, to hand to another instance of the same env (reset prefetching)."""
        return EpisodeStart.capture(self)

    def restore_episode_start(self, start: EpisodeStart) -> None:
        """Continue from a captured ``start_episode`` as if it had run here (bit for bit; tested)."""
        start.restore(self)

    def _try_reset(self) -> bool:
        """One start attempt at a new object pose (``episode_start.attempt_start``); False: try another pose."""
        return attempt_start(self)

    def step(self, action: np.ndarray):
        if self.proposal is None:
            raise GpaynError("call reset() before step()")
        if self._no_grasp:  # the episode that reset gave up on ends here, as a recorded failure with its cause
            self.steps += 1
            info = {"cause": NO_GRASP_CAUSE, "is_success": False, "n_contacts": self._n_contacts,
                    "object_z": float(self.data.qpos[self._obj_qadr + 2]), "ik_fallback": False}
            return self._observation(self.touch()), 0.0, False, True, info
        a = np.zeros(C.ACTION_DIM)
        a[self.action_dims] = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        ik_failed = self._apply(a * ACTION_SCALE)
        self.steps += 1
        out, touch = self._outcome(ik_failed)
        info = {"cause": out.cause, "is_success": out.is_success, "n_contacts": self._n_contacts,
                "object_z": float(self.data.qpos[self._obj_qadr + 2]), "ik_fallback": self._ik_fallback}
        return self._observation(touch), out.reward, out.terminated, out.truncated, info

    def _render_depth(self) -> tuple[np.ndarray, np.ndarray]:
        """Head-camera depth [m] and object mask (one render pass, see ``HeadCamera.depth_and_geom_mask``)."""
        if self.one_pass_render:
            return self.camera.depth_and_geom_mask(self.data, self._is_object_geom)
        depth = self.camera.depth(self.data)
        seg = self.camera.segmentation(self.data)
        return depth, self._is_object_geom[np.clip(seg, 0, None)] & (seg >= 0)

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self._viewer_camera is None:
            self._viewer_camera = HeadCamera(self.model, camera="side_cam")
        return self._viewer_camera.rgb(self.data)

    def close(self) -> None:
        self.camera.close()
        if self._viewer_camera is not None:
            self._viewer_camera.close()
