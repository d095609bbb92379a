"""Names and numbers of the simulated iCub world, stated once.

Values come from the G-PAYN reference code (hsp-iit/rl-icub-dexterous-manipulation) and its iKin model; see
``../shared/reference/upstream-gpayn-spec.md`` sections 1, 2, 5 and 9.
"""

from __future__ import annotations

import math

# --- timing -------------------------------------------------------------------------------------------------
TIMESTEP = 0.005
"""Physics step [s]."""
N_SUBSTEPS = 5
"""Physics steps per env step (40 Hz control)."""
MAX_EPISODE_STEPS = 2000
"""Episode cap in env steps (50 s of simulated time)."""

# --- world ----------------------------------------------------------------------------------------------------
ROBOT_ROOT_POS = (0.0, 0.0, 1.0)
"""The iCub root sits at world (0, 0, 1) facing -x (the table is at negative x)."""
TABLE_POS = (-0.68, 0.0, 0.9)
TABLE_HALF_SIZE = (0.5, 1.0, 0.05)
TABLE_TOP_Z = 0.95
"""Table top height [m]."""
MOVED_OBJECT_HEIGHT = 0.98
"""Object origin below this z [m] counts as moved/tipped (paper's ``moved_object_height``)."""
FALLEN_OBJECT_HEIGHT = 0.93
"""Object origin below this z [m] counts as fallen off the table."""
LIFT_HEIGHT = 0.10
"""Success: object origin raised this far [m] above its initial height."""
OBJECT_X_RANGE = (-0.4, -0.3)
OBJECT_Y_RANGE = (-0.1, 0.1)

# --- joints and actuators -------------------------------------------------------------------------------------
TORSO_JOINTS = ("torso_pitch", "torso_roll", "torso_yaw")
ARM_JOINTS = (
    "r_shoulder_pitch",
    "r_shoulder_roll",
    "r_shoulder_yaw",
    "r_elbow",
    "r_wrist_prosup",
    "r_wrist_pitch",
    "r_wrist_yaw",
)
NECK_JOINTS = ("neck_pitch", "neck_roll", "neck_yaw")
IK_JOINTS = ("torso_pitch", "torso_yaw", *ARM_JOINTS)
"""The 9 joints the IK drives; torso_roll stays at 0 as in the reference code."""
IK_TORSO_PITCH_MAX = 0.5
"""``limit_torso_pitch_ikin`` [rad]."""

# iKin ``right_v2.5`` limits [rad] and joint damping (the reference "ikin limits" model).
JOINT_RANGE = {
    "torso_pitch": (-0.38397, 1.46608),
    "torso_roll": (-0.68068, 0.68068),
    "torso_yaw": (-1.02974, 1.02974),
    "r_shoulder_pitch": (-1.66679, 0.08727),
    "r_shoulder_roll": (0.0, 2.80649),
    "r_shoulder_yaw": (-0.64577, 1.74533),
    "r_elbow": (0.09599, 1.85005),
    "r_wrist_prosup": (-0.87266, 0.87266),
    "r_wrist_pitch": (-1.13446, 0.17453),
    "r_wrist_yaw": (-0.43633, 0.43633),
    "neck_pitch": (-0.698, 0.384),
    "neck_roll": (-0.349, 0.349),
    "neck_yaw": (-0.873, 0.873),
}
JOINT_DAMPING = {
    "torso_pitch": 27.5,
    "torso_roll": 42.5,
    "torso_yaw": 27.5,
    "r_shoulder_pitch": 2.5,
    "r_shoulder_roll": 5.0,
    "r_shoulder_yaw": 2.5,
    "r_elbow": 5.0,
    "r_wrist_prosup": 1.0,
    "r_wrist_pitch": 1.0,
    "r_wrist_yaw": 1.0,
    "neck_pitch": 5.0,
    "neck_roll": 5.0,
    "neck_yaw": 2.5,
}
JOINT_KP = {
    "torso_pitch": 470.0,
    "torso_roll": 990.0,
    "torso_yaw": 975.0,
    "r_shoulder_pitch": 800.0,
    "r_shoulder_roll": 200.0,
    "r_shoulder_yaw": 200.0,
    "r_elbow": 200.0,
    "r_wrist_prosup": 195.0,
    "r_wrist_pitch": 100.0,
    "r_wrist_yaw": 105.0,
    "neck_pitch": 195.0,
    "neck_roll": 460.0,
    "neck_yaw": 195.0,
}
INITIAL_QPOS = {
    "torso_pitch": 0.0,
    "torso_roll": 0.0,
    "torso_yaw": 0.0,
    "r_shoulder_pitch": -0.159,
    "r_shoulder_roll": 1.3,
    "r_shoulder_yaw": 0.183,
    "r_elbow": 1.7,
    "r_wrist_prosup": -0.5,
    "r_wrist_pitch": 0.0,
    "r_wrist_yaw": 0.0,
    "neck_pitch": -0.5,
    "neck_roll": 0.0,
    "neck_yaw": 0.0,
}

HAND_ACTUATORS = (
    "r_hand_finger",
    "r_thumb_oppose",
    "r_thumb_proximal",
    "r_thumb_distal",
    "r_index_proximal",
    "r_index_distal",
    "r_middle_proximal",
    "r_middle_distal",
    "r_pinky",
)
"""The 9 right-hand actuators, in the reference actuator order (= observation ``joints`` and action[6:15])."""
HAND_INITIAL_CTRL = (0.01, math.pi / 2, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.3)
"""Reset finger targets: fingers open, thumb opposed (its maximum), pinky 0.3."""

FINGERS = ("thumb", "index", "middle", "ring", "little")
"""Order of the ``touch`` observation."""
FINGERTIP_GEOMS = tuple(f"r_hand_{f}_3_collision" for f in FINGERS)

EEF_BODY = "r_hand_dh_frame"
EEF_SITE = "r_hand_dh_frame_site"

# --- action scaling -------------------------------------------------------------------------------------------
MAX_DELTA_POS = 0.002
"""Cartesian position bound per step [m]."""
MAX_DELTA_ROT = 0.01
"""Cartesian Euler-angle bound per step [rad]."""
MAX_DELTA_FINGER = 0.2
"""Finger actuator bound per step [rad or tendon units]; the pinky gets twice this."""
ACTION_DIM = 6 + len(HAND_ACTUATORS)

# --- IK ---------------------------------------------------------------------------------------------------------
IK_FAILURE_RESIDUAL = 0.03
"""A position residual at or above this [m] is an IK failure (ends the episode)."""

# --- camera ------------------------------------------------------------------------------------------------------
CAMERA_NAME = "head_cam"
CAMERA_WIDTH = 640
CAMERA_HEIGHT = 480
CAMERA_FOVY_DEG = 42.4608673089277
CAMERA_POS_IN_HEAD = (0.043454, 0.217822, 0.0835957)
CAMERA_QUAT_IN_HEAD = (-0.0233008, 0.0078341, 0.9825643, 0.1842908)
FRONT_CAMERA_NAME = "front_cam"

# --- collision groups ----------------------------------------------------------------------------------------------
# Robot geoms collide with the world (table, objects) but never with each other: self-collision of the arm is not
# part of the task and the reference code excluded most of it anyway.
ROBOT_CONTYPE = 2
ROBOT_CONAFFINITY = 1
WORLD_CONTYPE = 1
WORLD_CONAFFINITY = 3
