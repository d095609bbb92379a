"""Compose the world: the robot (``envs.robot.build_icub_right``: iCub upper body, right hand, actuators, head
camera) + table + one object + the scene's cameras and lights, as one MjSpec.

Options follow the reference model (5 ms step, pyramidal cone, 20 solver and noslip iterations). Only the neck,
torso, right arm and right hand are actuated (position servos with the reference gains); the neck holds its initial
posture so the head camera, turned towards the object, looks down at the table. ``python -m envs.export_assets``
writes this world as ``assets/scene_<object>.xml`` including the robot file ``assets/icub/icub_right.xml``.
"""

from __future__ import annotations

import mujoco

from envs import constants as C
from envs.objects import ObjectSpec, add_object
from envs.robot import build_icub_right


def _set_options(spec: mujoco.MjSpec) -> None:
    spec.modelname = "icub_grasp"
    spec.option.timestep = C.TIMESTEP
    spec.option.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    spec.option.iterations = 20
    spec.option.noslip_iterations = 20
    spec.option.noslip_tolerance = 1e-6
    spec.visual.global_.offwidth = 800
    spec.visual.global_.offheight = 800
    spec.visual.quality.shadowsize = 2048
    spec.compiler.autolimits = True


def _add_table_and_room(spec: mujoco.MjSpec) -> None:
    spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=[0.25, 0.3, 0.35], rgb2=[0.2, 0.25, 0.3], width=256, height=256)
    spec.add_material(name="grid", textures=["", "grid"], texrepeat=[8, 8])
    world = spec.worldbody
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.05], material="grid",
                   contype=0, conaffinity=0)
    world.add_light(name="top", pos=[0, 0, 3.0], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                    diffuse=[0.6, 0.6, 0.6])
    world.add_light(name="front", pos=[-1.2, 0.0, 2.0], dir=[0.5, 0, -0.8], diffuse=[0.4, 0.4, 0.4])
    table = world.add_body(name="table", pos=list(C.TABLE_POS))
    top = table.add_geom(name="table_collision", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(C.TABLE_HALF_SIZE),
                         rgba=[0.6, 0.45, 0.3, 1])
    top.contype, top.conaffinity = C.WORLD_CONTYPE, C.WORLD_CONAFFINITY
    for sx in (-1, 1):
        for sy in (-1, 1):
            table.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.05, 0.45, 0], pos=[0.4 * sx, 0.9 * sy, -0.5],
                           rgba=[0.45, 0.33, 0.22, 1], contype=0, conaffinity=0)


def _add_scene_cameras(spec: mujoco.MjSpec) -> None:
    spec.worldbody.add_camera(name=C.FRONT_CAMERA_NAME, pos=[-0.75, 0.0, 1.15], quat=[-0.5, -0.5, 0.5, 0.5], fovy=70)
    spec.worldbody.add_camera(name="side_cam", pos=[-0.35, -0.75, 1.2], xyaxes=[1, 0, 0, 0, 0.4, 0.9], fovy=55)


def build_scene_spec(obj: ObjectSpec, object_pos: tuple[float, float, float] | None = None) -> mujoco.MjSpec:
    """The full world for one object. The object starts at ``object_pos`` (default: centre of the reset area)."""
    spec = build_icub_right(gaze_target=obj.name)
    _set_options(spec)
    _add_table_and_room(spec)
    if object_pos is None:
        object_pos = (sum(C.OBJECT_X_RANGE) / 2, 0.0, C.TABLE_TOP_Z + obj.rest_height)
    add_object(spec, obj, object_pos)
    _add_scene_cameras(spec)
    return spec


def build_scene(obj: ObjectSpec) -> mujoco.MjModel:
    """Compile the world for one object."""
    return build_scene_spec(obj).compile()
