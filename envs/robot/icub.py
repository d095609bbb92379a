"""iCub v2.5 torso, right arm and head, loaded from the ``icub-models`` URDF through ``mujoco.MjSpec``, with their
position servos and the head camera.

The URDF is the kinematic source of truth (its frames equal the reference MJCF's). We drop the legs, the left arm and
the sensor/skin frames, put the root at world (0, 0, 1), replace the URDF joint limits with the iKin ones, and remove
the rigid hand mesh (our articulated hand replaces it, see ``hand.py``). The links, joints and servos use the
default class ``upper_body`` (``classes.py``).
"""

from __future__ import annotations

import functools
from pathlib import Path

import mujoco

from envs import constants as C
from envs.errors import ModelBuildError
from envs.robot.classes import UPPER_BODY, robot_class

ROOT_BODY = "root_link"
"""The robot's root body (static: the compiler fuses it into the world)."""
SERVOED_JOINTS = (*C.TORSO_JOINTS, *C.NECK_JOINTS, *C.ARM_JOINTS)
_DROP_SUBTREES = ("r_hip_1", "l_hip_1", "l_shoulder_1")
_LEAF_MARKERS = ("skin", "gyro", "imu", "back_contact")


@functools.lru_cache(maxsize=1)
def icub_urdf_text() -> str:
    """URDF text with ``package://iCub/`` mesh URIs resolved to the installed ``icub-models`` share folder."""
    try:
        import icub_models
    except ImportError as exc:  # pragma: no cover - dependency of the project
        raise ModelBuildError("the 'icub-models' package is required: pip install icub-models") from exc
    urdf = Path(str(icub_models.get_model_file("iCubGazeboV2_5")))
    share = urdf.parents[2]  # .../share/iCub
    if not urdf.is_file():
        raise ModelBuildError(f"icub-models URDF not found at {urdf}")
    return urdf.read_text().replace("package://iCub/", f"{share}/")


def _delete_unused(spec: mujoco.MjSpec) -> None:
    for name in _DROP_SUBTREES:
        spec.delete(spec.body(name))
    for body in list(spec.bodies):
        if any(m in body.name for m in _LEAF_MARKERS) and not body.bodies:
            spec.delete(body)


def _delete_unused_meshes(spec: mujoco.MjSpec) -> None:
    used = {g.meshname for g in spec.geoms if g.meshname}
    for mesh in list(spec.meshes):
        if mesh.name not in used:
            spec.delete(mesh)


def load_icub_upper_body() -> mujoco.MjSpec:
    """Return an MjSpec of the fixed-base iCub upper body (torso 3, neck 3, right arm 7 joints), no actuators."""
    spec = mujoco.MjSpec.from_string(icub_urdf_text())
    _delete_unused(spec)
    spec.body(ROOT_BODY).pos = list(C.ROBOT_ROOT_POS)
    upper = robot_class(spec, UPPER_BODY)
    for joint in spec.joints:
        if joint.name in C.JOINT_RANGE:
            joint.classname = upper
            joint.range = list(C.JOINT_RANGE[joint.name])
            joint.limited = upper.joint.limited
            joint.damping = [C.JOINT_DAMPING[joint.name], 0.0, 0.0]
            joint.armature = upper.joint.armature
    # The URDF's right hand is one rigid mesh with fingers; our articulated hand replaces it.
    for geom in list(spec.body("r_hand").geoms):
        spec.delete(geom)
    _delete_unused_meshes(spec)
    for geom in spec.geoms:
        geom.classname = upper
        geom.contype, geom.conaffinity = upper.geom.contype, upper.geom.conaffinity
        geom.rgba = upper.geom.rgba
    return spec


def add_upper_body_servos(spec: mujoco.MjSpec) -> None:
    """Position servos on the torso, neck and arm joints (reference gains, control range = the joint's iKin range)."""
    upper = robot_class(spec, UPPER_BODY)
    for joint in SERVOED_JOINTS:
        act = spec.add_actuator(name=joint, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT, default=upper)
        act.set_to_position(kp=C.JOINT_KP[joint])
        act.ctrlrange = list(C.JOINT_RANGE[joint])  # limited: class upper_body


def add_head_camera(spec: mujoco.MjSpec, target: str) -> None:
    """The head RGB-D camera: fixed in the head, always turned towards body ``target`` (the scene's object)."""
    spec.body("head").add_camera(name=C.CAMERA_NAME, pos=list(C.CAMERA_POS_IN_HEAD),
                                 quat=list(C.CAMERA_QUAT_IN_HEAD), fovy=C.CAMERA_FOVY_DEG,
                                 mode=mujoco.mjtCamLight.mjCAMLIGHT_TARGETBODY, targetbody=target)
