"""iCub v2.5 torso, right arm and head, loaded from the ``icub-models`` URDF through ``mujoco.MjSpec``.

The URDF is the kinematic source of truth (its frames equal the reference MJCF's). We drop the legs, the left arm and
the sensor/skin frames, put the root at world (0, 0, 1), replace the URDF joint limits with the iKin ones, and remove
the rigid hand mesh (our articulated hand replaces it, see ``hand.py``).
"""

from __future__ import annotations

import functools
from pathlib import Path

import mujoco

from envs import constants as C
from envs.errors import ModelBuildError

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
    spec.body("root_link").pos = list(C.ROBOT_ROOT_POS)
    for joint in spec.joints:
        if joint.name in C.JOINT_RANGE:
            joint.range = list(C.JOINT_RANGE[joint.name])
            joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.damping = [C.JOINT_DAMPING[joint.name], 0.0, 0.0]
            joint.armature = 0.01
    # The URDF's right hand is one rigid mesh with fingers; our articulated hand replaces it.
    for geom in list(spec.body("r_hand").geoms):
        spec.delete(geom)
    _delete_unused_meshes(spec)
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = C.ROBOT_CONTYPE, C.ROBOT_CONAFFINITY
        geom.rgba = [0.85, 0.85, 0.85, 1.0]
    return spec
