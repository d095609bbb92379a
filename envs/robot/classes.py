"""The robot's MJCF default classes: every value its geoms, joints, sites and actuators share, stated once.

``assets/icub/icub_right.xml`` writes them as its ``<default>`` tree (Menagerie's models as data), so a MuJoCo user
changes e.g. the fingertip friction once, in class ``fingertip``, for every finger and every scene:

    icub_right      every robot geom: collides with the world (table, object), never with the robot
      upper_body    the icub-models links (mesh geoms), their joints and the torso/neck/arm position servos
      hand          our hand's position servos and its invisible end-effector site
        palm        the palm box
        phalanx     a finger link: hinge about local +z with spring and damper, capsule with the reference contact
          fingertip the distal phalanx: stiffer spring; the touch geom (friction 3.5, contact priority 1)

Values are the reference MJCF's (spec sections 1.2-1.5). An element created with a class takes all of its values
and then sets only its own (pose, size, range, gains), so the compiled model is the one the values describe.
"""

from __future__ import annotations

import mujoco

from envs import constants as C

ROBOT = "icub_right"
UPPER_BODY = "upper_body"
HAND = "hand"
PALM = "palm"
PHALANX = "phalanx"
FINGERTIP = "fingertip"

PHALANX_FRICTION = (1.0, 0.05, 0.01)
FINGERTIP_FRICTION = (3.5, 0.05, 0.01)
FINGER_SOLIMP = (0.95, 0.95, 0.01, 0.5, 2.0)
FINGER_SOLREF = (0.01, 0.5)
FINGER_CONDIM = 4
PHALANX_STIFFNESS = 0.01
FINGERTIP_STIFFNESS = 3.0
PHALANX_DAMPING = 5.0
PHALANX_FRICTIONLOSS = 0.01
LINK_RGBA = (0.85, 0.85, 0.85, 1.0)


def _position_servo(actuator: mujoco.MjsActuator) -> None:
    """What ``set_to_position`` sets apart from the gain: affine bias, position input, limited control."""
    actuator.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    actuator.ctrlspec = 1  # input="pos"
    actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE


def add_classes(spec: mujoco.MjSpec) -> None:
    """Add the class tree above under ``spec``'s main class."""
    robot = spec.add_default(ROBOT, spec.default)
    robot.geom.contype, robot.geom.conaffinity = C.ROBOT_CONTYPE, C.ROBOT_CONAFFINITY

    upper = spec.add_default(UPPER_BODY, robot)
    upper.geom.type = mujoco.mjtGeom.mjGEOM_MESH
    upper.geom.rgba = list(LINK_RGBA)
    upper.joint.armature = 0.01
    upper.joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
    _position_servo(upper.actuator)

    hand = spec.add_default(HAND, robot)
    _position_servo(hand.actuator)
    hand.site.size = [0.005, 0.0, 0.0]
    hand.site.rgba = [0.0, 0.0, 0.0, 0.0]

    palm = spec.add_default(PALM, hand)
    palm.geom.type = mujoco.mjtGeom.mjGEOM_BOX
    palm.geom.rgba = [0.2, 0.2, 0.2, 1.0]

    phalanx = spec.add_default(PHALANX, hand)
    phalanx.joint.axis = [0.0, 0.0, 1.0]
    phalanx.joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
    phalanx.joint.armature = 1e-4
    phalanx.joint.stiffness = [PHALANX_STIFFNESS, 0.0, 0.0]
    phalanx.joint.damping = [PHALANX_DAMPING, 0.0, 0.0]
    phalanx.joint.frictionloss = PHALANX_FRICTIONLOSS
    phalanx.geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
    phalanx.geom.condim = FINGER_CONDIM
    phalanx.geom.friction = list(PHALANX_FRICTION)
    phalanx.geom.solimp = list(FINGER_SOLIMP)
    phalanx.geom.solref = list(FINGER_SOLREF)
    phalanx.geom.rgba = [0.9, 0.9, 0.9, 1.0]

    tip = spec.add_default(FINGERTIP, phalanx)
    tip.joint.stiffness = [FINGERTIP_STIFFNESS, 0.0, 0.0]
    tip.geom.friction = list(FINGERTIP_FRICTION)
    tip.geom.priority = 1
    tip.geom.rgba = [0.95, 0.55, 0.2, 1.0]


def robot_class(spec: mujoco.MjSpec, name: str) -> mujoco.MjsDefault:
    """The class ``name`` of ``spec`` (adding the robot's classes first if ``spec`` has none)."""
    if spec.find_default(ROBOT) is None:
        add_classes(spec)
    cls = spec.find_default(name)
    if cls is None:
        raise KeyError(f"no default class {name!r}; the robot's classes are {ROBOT}, {UPPER_BODY}, {HAND}, {PALM}, "
                       f"{PHALANX}, {FINGERTIP}")
    return cls
