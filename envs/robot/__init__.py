"""Robot model builders: the iCub torso/arm/head from ``icub-models`` and our own right hand, with their default
classes (``classes.py``); ``build_icub_right`` is the robot that ``assets/icub/icub_right.xml`` holds."""

import mujoco

from envs.robot.hand import add_right_hand
from envs.robot.icub import add_head_camera, add_upper_body_servos, load_icub_upper_body

__all__ = ["add_head_camera", "add_right_hand", "add_upper_body_servos", "build_icub_right", "load_icub_upper_body"]


def build_icub_right(gaze_target: str) -> mujoco.MjSpec:
    """The whole robot: upper body, our right hand, tendons, the 22 position servos (9 hand actuators first, in the
    reference order, then torso, neck and arm) and the head camera turned towards body ``gaze_target``."""
    spec = load_icub_upper_body()
    add_right_hand(spec)
    add_upper_body_servos(spec)
    add_head_camera(spec, gaze_target)
    return spec
