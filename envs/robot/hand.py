"""Our articulated iCub right hand: 20 joints, 9 position actuators, fixed tendons, primitive collision geometry.

Kinematics (body frames, joint axes, ranges, springs), actuator gains and contact parameters are the reference
MJCF's (spec sections 1.2-1.5). The reference used the iCub phalanx meshes, which are not public; we use capsules of
the real phalanx lengths and a box palm. Each phalanx body's link runs along its local +x and flexes about +z.
The distal phalanges are the five fingertip touch geoms (``r_hand_<finger>_3_collision``), with friction 3.5 and
contact priority 1 so their parameters win in fingertip-object contacts. Shared values live in the default classes
``hand``, ``palm``, ``phalanx`` and ``fingertip`` (``classes.py``); this module states each link's own numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco

from envs import constants as C
from envs.robot.classes import FINGERTIP, HAND, PALM, PHALANX, robot_class

_HALF_PI = 1.5708


@dataclass(frozen=True)
class Phalanx:
    """One finger link: its body frame in the parent, joint range/ref, and capsule length along +x; spring
    stiffness, damping and friction loss where they differ from the link's class (``phalanx``, distal: ``fingertip``).
    """

    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    range: tuple[float, float]
    length: float
    ref: float = 0.0
    stiffness: float | None = None
    damping: float | None = None
    frictionloss: float | None = None
    radius: float = 0.0065


_X90 = (0.707107, 0.707107, 0.0, 0.0)
_XM90 = (0.707107, -0.707107, 0.0, 0.0)
_ID = (1.0, 0.0, 0.0, 0.0)

# Finger name -> 4 phalanges (0 = abduction/opposition, 1 proximal, 2 middle, 3 distal), reference frames.
FINGER_CHAINS: dict[str, tuple[Phalanx, ...]] = {
    "thumb": (
        Phalanx((-0.0318492, -0.0040568, 0.0192027), (0.0382606, 0.614855, -0.0162249, 0.787545), (0, _HALF_PI),
                0.0216),
        Phalanx((0.0211, 0.0049, 0.0), _XM90, (0, _HALF_PI), 0.026),
        Phalanx((0.026, 0.0, 0.0), _ID, (0, _HALF_PI), 0.022, stiffness=2.0),
        Phalanx((0.022, 0.0, 0.0), _ID, (0, _HALF_PI), 0.020, radius=0.0062),
    ),
    "index": (
        Phalanx((-0.0525584, 0.0051432, 0.0394733), (0.120133, 0.114274, -0.727348, 0.665939), (0, 0.349066),
                0.0149, ref=0.349066),
        Phalanx((0.0148, 0.00175, 0.0), _X90, (0, _HALF_PI), 0.0259),
        Phalanx((0.0259, 0.0, 0.0), _ID, (0, _HALF_PI), 0.022, stiffness=2.0),
        Phalanx((0.022, 0.0, 0.0), _ID, (0, _HALF_PI), 0.020, radius=0.006),
    ),
    "middle": (
        Phalanx((-0.0575405, 0.0060432, 0.023778), (0.0922959, 0.0922959, -0.701057, 0.701057), (-0.1, 0.1),
                0.0155, damping=1e6),
        Phalanx((0.0153, 0.0022, 0.0), _X90, (0, _HALF_PI), 0.0258),
        Phalanx((0.0258, 0.0, 0.0), _ID, (0, _HALF_PI), 0.024, stiffness=2.0),
        Phalanx((0.024, 0.0, 0.0), _ID, (0, _HALF_PI), 0.020, radius=0.006),
    ),
    "ring": (
        Phalanx((-0.0606911, 0.0054432, 0.00865823), (0.0851337, 0.0244894, -0.698657, 0.709951), (-0.349066, 0),
                0.0149, ref=-0.349066),
        Phalanx((0.0148, 0.00175, 0.0), _X90, (0, _HALF_PI), 0.0259),
        Phalanx((0.0259, 0.0, 0.0), _ID, (0, _HALF_PI), 0.022, stiffness=2.0, frictionloss=1.0),
        Phalanx((0.022, 0.0, 0.0), _ID, (0, _HALF_PI), 0.019, frictionloss=1.0, radius=0.0058),
    ),
    "little": (
        Phalanx((-0.063629, 0.0044432, -0.0101109), (0.0851337, 0.0244894, -0.698657, 0.709951), (-0.349066, 0),
                0.0149, ref=-0.349066),
        Phalanx((0.0148, -0.00175, 0.0), _X90, (0, _HALF_PI), 0.0219),
        Phalanx((0.0219, 0.0, 0.0), _ID, (0, _HALF_PI), 0.019, stiffness=2.0, frictionloss=1.0),
        Phalanx((0.019, 0.0, 0.0), _ID, (0, _HALF_PI), 0.017, frictionloss=1.0, radius=0.0055),
    ),
}

# Tendon name -> [(joint, coef)], then the actuator driving it (spec 1.3).
TENDONS: dict[str, tuple[tuple[str, float], ...]] = {
    "r_hand_finger_tendon": (("r_hand_index_0_joint", 1.0), ("r_hand_middle_0_joint", 0.0),
                             ("r_hand_ring_0_joint", -1.0), ("r_hand_little_0_joint", -1.0)),
    "r_thumb_distal_tendon": (("r_hand_thumb_2_joint", 1.0), ("r_hand_thumb_3_joint", 1.0)),
    "r_index_distal_tendon": (("r_hand_index_2_joint", 1.0), ("r_hand_index_3_joint", 1.0)),
    "r_middle_distal_tendon": (("r_hand_middle_2_joint", 1.0), ("r_hand_middle_3_joint", 1.0)),
    "r_pinky_tendon": tuple((f"r_hand_{f}_{i}_joint", 0.5) for f in ("little", "ring") for i in (1, 2, 3)),
}

# Actuator name -> (transmission kind, target, kp, ctrlrange), in the reference actuator order.
HAND_ACTUATOR_SPECS: dict[str, tuple[str, str, float, tuple[float, float]]] = {
    "r_hand_finger": ("tendon", "r_hand_finger_tendon", 25.0, (0.0, 1.046666667)),
    "r_thumb_oppose": ("joint", "r_hand_thumb_0_joint", 25.0, (0.0, _HALF_PI)),
    "r_thumb_proximal": ("joint", "r_hand_thumb_1_joint", 20.0, (0.0, _HALF_PI)),
    "r_thumb_distal": ("tendon", "r_thumb_distal_tendon", 20.0, (0.0, 2.965555556)),
    "r_index_proximal": ("joint", "r_hand_index_1_joint", 20.0, (0.0, _HALF_PI)),
    "r_index_distal": ("tendon", "r_index_distal_tendon", 20.0, (0.0, 2.965555556)),
    "r_middle_proximal": ("joint", "r_hand_middle_1_joint", 20.0, (0.0, _HALF_PI)),
    "r_middle_distal": ("tendon", "r_middle_distal_tendon", 25.0, (0.0, 2.965555556)),
    "r_pinky": ("tendon", "r_pinky_tendon", 25.0, (0.0, 4.36)),
}
assert tuple(HAND_ACTUATOR_SPECS) == C.HAND_ACTUATORS

# r_hand -> r_hand_dh_frame (iKin end-effector), reference numbers.
EEF_POS = (-0.05765429784284365, -0.005556799999999987, 0.013693832308330513)
EEF_QUAT = (0.09229593181512326, 0.09229593181512327, -0.7010573877867474, 0.7010573877867475)

# Palm box in the r_hand frame: spans the finger roots, back of the hand at +y, palm surface at the eef origin's y.
PALM_POS = (-0.036, 0.0035, 0.016)
PALM_HALF = (0.03, 0.009, 0.032)


def _add_finger(spec: mujoco.MjSpec, parent: mujoco.MjsBody, finger: str, chain: tuple[Phalanx, ...]) -> None:
    body = parent
    for i, ph in enumerate(chain):
        cls = robot_class(spec, FINGERTIP if i == len(chain) - 1 else PHALANX)
        body = body.add_body(name=f"r_hand_{finger}_{i}", pos=list(ph.pos), quat=list(ph.quat), mass=0.01,
                             inertia=[0.001, 0.001, 0.001])
        body.explicitinertial = True
        joint = body.add_joint(name=f"r_hand_{finger}_{i}_joint", default=cls, range=list(ph.range), ref=ph.ref)
        if ph.stiffness is not None:
            joint.stiffness = [ph.stiffness, 0.0, 0.0]
        if ph.damping is not None:
            joint.damping = [ph.damping, 0.0, 0.0]
        if ph.frictionloss is not None:
            joint.frictionloss = ph.frictionloss
        body.add_geom(name=f"r_hand_{finger}_{i}_collision", default=cls, fromto=[0, 0, 0, ph.length, 0, 0],
                      size=[ph.radius, 0, 0])


def add_right_hand(spec: mujoco.MjSpec) -> None:
    """Add palm, fingers, end-effector frame, tendons and the 9 hand actuators under body ``r_hand``."""
    hand = spec.body("r_hand")
    hand.add_geom(name="r_hand_palm_collision", default=robot_class(spec, PALM), pos=list(PALM_POS),
                  size=list(PALM_HALF))
    eef = spec.body(C.EEF_BODY)
    if eef is None:
        eef = hand.add_body(name=C.EEF_BODY)
    eef.pos, eef.quat = list(EEF_POS), list(EEF_QUAT)
    eef.add_site(name=C.EEF_SITE, default=robot_class(spec, HAND), type=mujoco.mjtGeom.mjGEOM_SPHERE)
    for finger, chain in FINGER_CHAINS.items():
        _add_finger(spec, hand, finger, chain)
    for name, joints in TENDONS.items():
        tendon = spec.add_tendon(name=name)
        for joint, coef in joints:
            tendon.wrap_joint(joint, coef)
    servo = robot_class(spec, HAND)
    for name, (kind, target, kp, ctrlrange) in HAND_ACTUATOR_SPECS.items():
        act = spec.add_actuator(name=name, target=target, default=servo,
                                trntype=mujoco.mjtTrn.mjTRN_TENDON if kind == "tendon" else mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=kp)
        act.ctrlrange = list(ctrlrange)  # limited: class hand


def hand_joint_qpos(actuator_values: dict[str, float]) -> dict[str, float]:
    """Spread tendon-actuator values over their joints as the reference does: value / (coef * n_nonzero)."""
    out: dict[str, float] = {}
    for name, value in actuator_values.items():
        kind, target, _, _ = HAND_ACTUATOR_SPECS[name]
        if kind == "joint":
            out[target] = value
            continue
        joints = TENDONS[target]
        n = sum(1 for _, c in joints if c != 0.0)
        for joint, coef in joints:
            out[joint] = value / (coef * n) if coef != 0.0 else 0.0
    return out


