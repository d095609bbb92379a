"""Robot model builders: the iCub torso/arm/head from ``icub-models`` and our own right hand."""

from envs.robot.hand import add_right_hand
from envs.robot.icub import load_icub_upper_body

__all__ = ["add_right_hand", "load_icub_upper_body"]
