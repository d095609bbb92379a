"""The IK's own kinematic model of the iCub: the 9-dof chain from the torso to the right hand's end-effector site.

The IK solves on this reduced model rather than the simulation's, so the fingers and the object never enter the QP:
torso_roll and the neck are removed (the reference's iKin chain blocks torso_roll), and torso pitch is capped at
``constants.IK_TORSO_PITCH_MAX``.
"""

from __future__ import annotations

import mujoco

from envs import constants as C
from envs.robot.hand import EEF_POS, EEF_QUAT
from envs.robot.icub import load_icub_upper_body


def ik_model() -> mujoco.MjModel:
    """Compile the chain; its joints are exactly ``constants.IK_JOINTS``, in that order."""
    spec = load_icub_upper_body()
    for name in ("torso_roll", *C.NECK_JOINTS):
        spec.delete(spec.joint(name))
    spec.joint("torso_pitch").range = [C.JOINT_RANGE["torso_pitch"][0], C.IK_TORSO_PITCH_MAX]
    hand = spec.body("r_hand")
    eef = spec.body(C.EEF_BODY) or hand.add_body(name=C.EEF_BODY)
    eef.pos, eef.quat = list(EEF_POS), list(EEF_QUAT)
    eef.add_site(name=C.EEF_SITE)
    model = spec.compile()
    names = tuple(model.joint(i).name for i in range(model.njnt))
    if names != C.IK_JOINTS:
        raise RuntimeError(f"IK model joints {names} differ from {C.IK_JOINTS}")
    return model

