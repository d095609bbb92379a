"""``true_pose``: a privileged generator that reads the object's true pose and box extents.

It stands in for the perception-based generators (superquadric, VGN) when a known-good grasp is wanted: a top-down
pinch across the object's narrowest horizontal side, palm down, fingers across the short side so the thumb and the
fingers close on opposite faces. Candidates over the two finger directions and a few heights are checked for
reachability in order.
"""

from __future__ import annotations

import numpy as np

from envs.grasping.base import GraspProposal, GraspScene, NoGraspFound, Timer, is_reachable

PALM_ABOVE_TOP = 0.012
"""Height of the palm (eef origin) above the object's top face at the grasp [m]."""
THUMB_BEHIND_EEF = 0.026
"""The opposed thumb hangs this far [m] behind the eef origin (towards the wrist, along -x of the eef frame)."""
THUMB_CLEARANCE = 0.0095
"""Thumb radius + margin [m] kept between the thumb and the near face during the descent."""


def _top_down_rotation(finger_dir: np.ndarray) -> np.ndarray:
    """Palm down (eef z = -world z), fingers (eef x) along ``finger_dir`` (horizontal)."""
    x = finger_dir / np.linalg.norm(finger_dir)
    z = np.array([0.0, 0.0, -1.0])
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


class TruePoseGenerator:
    name = "true_pose"

    def propose(self, scene: GraspScene) -> GraspProposal:
        with Timer() as t:
            body = scene.data.body(scene.object.name)
            center = body.xpos.copy()
            R = body.xmat.reshape(3, 3)
            ext = np.asarray(scene.object.extents)
            # Narrowest horizontal axis of the resting frame: the fingers close across it.
            narrow = 0 if ext[0] <= ext[1] else 1
            across = R[:, narrow].copy()
            across[2] = 0.0
            top = center[2] + ext[2] / 2.0
            # Shift the eef back so the descending thumb clears the near face and the fingers reach the far one.
            back = max(0.0, ext[narrow] / 2.0 + THUMB_CLEARANCE - THUMB_BEHIND_EEF)
            chosen = None
            for sign in (1.0, -1.0):
                rot = _top_down_rotation(sign * across)
                pos = np.array([center[0], center[1], top + PALM_ABOVE_TOP]) - back * rot[:, 0]
                if is_reachable(scene, pos + np.array([0, 0, 0.1]), rot) and is_reachable(scene, pos, rot):
                    chosen = (pos, rot)
                    break
        if chosen is None:
            raise NoGraspFound(f"no reachable top-down grasp for {scene.object.name} at {center.round(3).tolist()}")
        return GraspProposal(position=chosen[0], rotation=chosen[1], object_center=center, score=1.0,
                             generator=self.name, elapsed_s=t.elapsed)
