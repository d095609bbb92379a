"""``vgn``: a point-cloud generator that behaves like the reference's VGN planner (spec 4.3), without the network.

What is kept from the reference: the candidates are top-down two-finger (Panda) grasps, mapped to the iCub hand by
a fixed rotation; they are tried in decreasing score and the first one whose grasp and 10 cm pre-grasp poses are
reachable is returned. What differs, knowingly:

- The score is geometric, not VGN's learned quality: how well the object's width along the closing direction (in
  the slab the fingers sweep) fits the hand, narrower being better, as an antipodal pinch wants.
- The object centre. The reference uses the cloud's median point minus 5 cm in z (spec 4.3). On this camera's
  one-view clouds the median sits 2-3 cm towards the camera in xy and on the top face in z (4-9 cm above the centre
  of the proxies), and the centre is both an observation and the end of the approach line, so the default
  ``center="footprint"`` takes the centre of the cloud's smallest xy rectangle and the middle between the table
  and the cloud's top (within a few mm on the proxies). ``center="median"`` is the median point; with
  ``center_z_offset=-0.05`` it is the reference's centre.
- The Panda -> iCub rotation. The reference turns the VGN pose by -45 deg about the gripper's closing axis because
  its hand's approach is the 45 deg x+z direction of the DH frame. In this model's verified end-effector frame the
  approach is the palm normal (z) and the thumb-to-fingers closing direction is x (see ``true_pose``), so the same
  mapping is a 90 deg turn about the approach axis (``PANDA_TO_ICUB``): the Panda's closing axis y becomes the
  hand's x, the approach stays z.
- The reference's orientation bug (VGN-frame rotations used in the world frame) is not reproduced.

A real VGN network would replace the scorer; ``weights`` (or ``GPAYN_VGN_WEIGHTS``) asks for it, and the generator
then refuses to run with a clear error rather than silently falling back.
"""

from __future__ import annotations

import importlib.util
import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from envs import constants as C
from envs.errors import GpaynError
from envs.grasping.base import GraspProposal, GraspScene, NoGraspFound, Timer, first_reachable
from envs.grasping.superquadric import scene_cloud
from envs.grasping.superquadric_fit import RESTING_TOLERANCE, footprint_rectangle
from envs.grasping.superquadric_grasps import MAX_GRASP_WIDTH, thumb_back_shift, width_score
from envs.grasping.true_pose import PALM_ABOVE_TOP
from envs.perception.pointcloud import EmptyPointCloud

log = logging.getLogger(__name__)

PANDA_TO_ICUB = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
"""Rz(+90 deg): iCub eef axes in the Panda grasp frame (x_icub = y_panda closing, z_icub = z_panda approach)."""
N_YAWS = 12
"""Closing directions tried over 180 deg (15 deg apart); each with both hand flips."""
FINGER_REACH = 0.06
"""Depth below the local top the fingers wrap [m]: only points in this band count towards the width."""
FINGER_HALF_BREADTH = 0.015
"""Half-width of the slab the fingers and thumb sweep across the closing direction [m]."""
MIN_SLAB_POINTS = 20
OFF_CENTER_PENALTY = 2.0
"""Score lost per metre the grasp is off the object centre estimate, so central grasps win ties."""
WEIGHTS_ENV = "GPAYN_VGN_WEIGHTS"


@dataclass(frozen=True)
class PinchCandidate:
    position: np.ndarray
    rotation: np.ndarray
    width: float
    score: float


def _panda_top_down(closing: np.ndarray) -> np.ndarray:
    """VGN/Panda grasp frame for a top-down grasp: z approach (down), y the fingers' closing axis."""
    z = np.array([0.0, 0.0, -1.0])
    y = closing / np.linalg.norm(closing)
    return np.column_stack([np.cross(y, z), y, z])


def pinch_candidates(points: np.ndarray, center: np.ndarray, n_yaws: int = N_YAWS) -> list[PinchCandidate]:
    """Top-down pinches over ``n_yaws`` closing directions (both flips), scored by width fit, best first."""
    out: list[PinchCandidate] = []
    for yaw in np.arange(n_yaws) * np.pi / n_yaws:
        u = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        v = np.array([-u[1], u[0], 0.0])
        # The slab the hand sweeps through the centre, and the band of it the fingers reach from the top.
        slab = points[np.abs((points - center) @ v) < FINGER_HALF_BREADTH]
        if len(slab) < MIN_SLAB_POINTS:
            continue
        top = float(np.quantile(slab[:, 2], 0.98))
        band = slab[slab[:, 2] > top - FINGER_REACH]
        along = (band - center) @ u
        lo, hi = np.quantile(along, [0.01, 0.99])
        width = float(hi - lo)
        if width > MAX_GRASP_WIDTH:
            continue
        mid = center + u * (lo + hi) / 2.0
        for sign in (1.0, -1.0):
            rot = _panda_top_down(sign * u) @ PANDA_TO_ICUB
            pos = np.array([mid[0], mid[1], top + PALM_ABOVE_TOP]) - thumb_back_shift(width / 2.0) * rot[:, 0]
            score = width_score(width) - OFF_CENTER_PENALTY * float(np.linalg.norm((mid - center)[:2]))
            out.append(PinchCandidate(pos, rot, width, score))
    return sorted(out, key=lambda c: -c.score)


def object_center(points: np.ndarray, mode: Literal["footprint", "median"] = "footprint",
                  table_z: float = C.TABLE_TOP_Z) -> np.ndarray:
    """Centre estimate of a one-view cloud: footprint-rectangle centre at mid-height, or the median point."""
    if mode == "median":
        return np.median(points, axis=0)
    if mode != "footprint":
        raise GpaynError(f"unknown centre mode {mode!r}; valid choices: footprint, median")
    xy, _, _ = footprint_rectangle(points[:, :2])
    lo, hi = float(points[:, 2].min()), float(np.quantile(points[:, 2], 0.995))
    if lo < table_z + RESTING_TOLERANCE:
        lo = table_z  # resting on the table: its bottom is the table top, seen or not
    return np.array([xy[0], xy[1], (lo + hi) / 2.0])


def _require_vgn(weights: Path) -> None:
    if not weights.is_file():
        raise GpaynError(f"VGN weights file not found: {weights}")
    missing = [m for m in ("vgn", "open3d", "torch") if importlib.util.find_spec(m) is None]
    if missing:
        raise GpaynError(f"VGN weights {weights} were given, so the real VGN network is required, but its "
                         f"dependencies are missing: {', '.join(missing)} (install ethz-asl/vgn and open3d, or drop "
                         f"the weights / unset {WEIGHTS_ENV} to use the geometric scorer)")
    raise GpaynError(f"VGN weights {weights} were given, but running the VGN network is not implemented in gpayn; "
                     f"drop the weights (unset {WEIGHTS_ENV}) to use the geometric scorer")


class VgnGenerator:
    """Top-down pinches on the depth cloud around its centre estimate; geometric scorer unless VGN ``weights`` are
    given (then a clear error: the network itself is not wired in). ``weights`` defaults to ``GPAYN_VGN_WEIGHTS``."""

    name = "vgn"

    def __init__(self, *, weights: str | Path | None = None, center: Literal["footprint", "median"] = "footprint",
                 center_z_offset: float = 0.0, noise_std: float = 0.0, max_points: int | None = 4000) -> None:
        weights = weights if weights is not None else os.environ.get(WEIGHTS_ENV) or None
        self.weights = Path(weights) if weights is not None else None
        if self.weights is not None:
            _require_vgn(self.weights)
        log.info("vgn: no network weights given; ranking top-down pinches with the geometric (antipodal width) "
                 "scorer")
        if center not in ("footprint", "median"):
            raise GpaynError(f"unknown centre mode {center!r}; valid choices: footprint, median")
        self.center, self.center_z_offset = center, center_z_offset
        self.noise_std, self.max_points = noise_std, max_points

    def propose(self, scene: GraspScene) -> GraspProposal:
        with Timer() as t:
            try:
                points = scene_cloud(scene, self.name, noise_std=self.noise_std, max_points=self.max_points,
                                     rng=scene.rng)
            except EmptyPointCloud as exc:
                raise NoGraspFound(f"{self.name}: {exc}") from exc
            center = object_center(points, self.center) + np.array([0.0, 0.0, self.center_z_offset])
            candidates = pinch_candidates(points, center)
            chosen, checked = first_reachable(scene, candidates, center, self.name)
        if chosen is None:
            raise NoGraspFound(f"{self.name}: none of {len(candidates)} top-down pinches on {scene.object.name} "
                               f"(centre {center.round(3).tolist()}) is reachable")
        log.debug("%s: width %.3f m, %d/%d candidates checked, %.2f s", self.name, chosen.width, checked,
                  len(candidates), t.elapsed)
        extras = {"scorer": "geometric", "center_mode": self.center, "grasp_kind": "top", "grasp_type": 1,
                  "grasp_width": chosen.width,
                  "n_points": len(points), "candidates": len(candidates), "candidates_checked": checked}
        return GraspProposal(position=chosen.position, rotation=chosen.rotation, object_center=center,
                             score=chosen.score, generator=self.name, elapsed_s=t.elapsed, extras=extras)
