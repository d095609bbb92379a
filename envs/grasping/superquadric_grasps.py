"""Analytic hand poses on a fitted superquadric, ranked best first.

The reference planner optimises the hand pose with superquadric-lib; here a handful of candidates are placed on the
fitted shape with the hand geometry ``true_pose`` verified with the scripted demonstrator: top-down pinches (palm
down, fingers along one horizontal axis, both signs) and lateral grasps (palm facing a side face, fingers
horizontal). They are ranked by grasp width (narrower within the hand's span is better) and by approach type
(top-down preferred for low objects, lateral for tall ones); reachability is left to the generator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from envs import constants as C
from envs.grasping.superquadric_shape import Superquadric
from envs.grasping.true_pose import PALM_ABOVE_TOP, THUMB_BEHIND_EEF, THUMB_CLEARANCE

MAX_GRASP_WIDTH = 0.08
"""Widest object span [m] the hand closes around (thumb to fingertips); wider candidates are dropped."""
TALL_OBJECT_HEIGHT = 0.15
"""Objects taller than this [m] prefer lateral grasps; lower ones top-down."""
TYPE_PREFERENCE = 0.5
"""Score bonus of the preferred approach type (the width term spans [0, 1])."""
THUMB_UP_BONUS = 0.1
"""Lateral grasps with the thumb on top suit the right hand's wrist range better."""
LATERAL_PALM_GAP = PALM_ABOVE_TOP
"""Gap between the palm and the side face at a lateral grasp [m], as above the top face for top-down ones."""
LATERAL_MIN_HEIGHT = 0.04
"""Lowest eef height above the table for lateral grasps [m]: the hand's little-finger side hangs below it."""

_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class GraspCandidate:
    kind: str
    """Either "top" (palm down) or "side" (palm facing a side face)."""
    position: np.ndarray
    rotation: np.ndarray
    width: float
    """Object span along the fingers' direction, between thumb and fingertips [m]."""
    score: float


def _horizontal(v: np.ndarray) -> np.ndarray | None:
    h = np.array([v[0], v[1], 0.0])
    n = np.linalg.norm(h)
    return h / n if n > 1e-6 else None


def thumb_back_shift(half_width: float) -> float:
    """Shift of the eef towards the wrist so the thumb clears the near face and the fingers reach the far one."""
    return max(0.0, half_width + THUMB_CLEARANCE - THUMB_BEHIND_EEF)


def width_score(width: float) -> float:
    """1 for a zero-width pinch, 0 at the hand's span: narrower grasps are surer (fingertips meet the faces)."""
    return 1.0 - width / MAX_GRASP_WIDTH


def grasp_candidates(sq: Superquadric, table_z: float = C.TABLE_TOP_Z) -> list[GraspCandidate]:
    """Top-down and lateral hand poses on ``sq``, best score first (reachability is not checked here)."""
    height = sq.top_z - table_z
    low = height <= TALL_OBJECT_HEIGHT
    # The two most horizontal local axes span the object's footprint.
    horiz_axes = np.argsort(np.abs(sq.rotation[2]))[:2]
    out: list[GraspCandidate] = []
    for k in horiz_axes:
        axis = _horizontal(sq.rotation[:, k])
        if axis is None:
            continue
        for sign in (1.0, -1.0):
            d = sign * axis
            # Top-down: palm down, fingers along d; the hand closes across the object's extent along d.
            half = sq.support(d)
            if 2 * half <= MAX_GRASP_WIDTH:
                rot = np.column_stack([d, np.cross(-_UP, d), -_UP])
                pos = np.array([sq.center[0], sq.center[1], sq.top_z + PALM_ABOVE_TOP]) - thumb_back_shift(half) * d
                score = width_score(2 * half) + (TYPE_PREFERENCE if low else 0.0)
                out.append(GraspCandidate("top", pos, rot, 2 * half, score))
            # Lateral: palm facing the side face whose outward normal is d, fingers horizontal across it.
            for thumb_up in (True, False):
                x = np.cross(_UP, d) * (1.0 if thumb_up else -1.0)
                half_x = sq.support(x)
                if 2 * half_x > MAX_GRASP_WIDTH:
                    continue
                z = -d
                rot = np.column_stack([x, np.cross(z, x), z])
                pos = sq.center + d * (sq.support(d) + LATERAL_PALM_GAP) - thumb_back_shift(half_x) * x
                pos[2] = max(sq.center[2], table_z + LATERAL_MIN_HEIGHT)
                score = (width_score(2 * half_x) + (0.0 if low else TYPE_PREFERENCE)
                         + (THUMB_UP_BONUS if thumb_up else 0.0))
                out.append(GraspCandidate("side", pos, rot, 2 * half_x, score))
    return sorted(out, key=lambda c: -c.score)
