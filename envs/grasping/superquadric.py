"""``superquadric``: fit one superquadric to the object's depth cloud and place the hand on it.

The reference planner (spec 4.2) does both with robotology's superquadric-lib (Ipopt). Here the generator ties three
steps: the head camera's object cloud (``scene_cloud``), a SciPy fit (``superquadric_fit``) and analytic hand poses
on the fitted shape (``superquadric_grasps``). It returns the best candidate whose grasp and 10 cm pre-grasp poses
pass the IK reachability check.
"""

from __future__ import annotations

import logging

import numpy as np

from envs import constants as C
from envs.errors import GpaynError
from envs.grasping.base import GraspProposal, GraspScene, NoGraspFound, Timer, first_reachable
from envs.grasping.superquadric_fit import fit_superquadric
from envs.grasping.superquadric_grasps import grasp_candidates
from envs.grasping.superquadric_residuals import FitSettings
from envs.perception.pointcloud import EmptyPointCloud, object_point_cloud

log = logging.getLogger(__name__)


def scene_cloud(scene: GraspScene, who: str, *, noise_std: float = 0.0, max_points: int | None = None,
                rng: np.random.Generator | None = None) -> np.ndarray:
    """The object's world-frame cloud seen by the head camera now (raises ``GpaynError`` if rendering is off)."""
    if scene.render_depth is None:
        raise GpaynError(f"the {who!r} grasp generator needs the head camera's depth image (offscreen rendering, "
                         "e.g. MUJOCO_GL=egl)")
    depth, mask = scene.render_depth()
    cam = scene.data.camera(C.CAMERA_NAME)
    return object_point_cloud(depth, mask, cam.xpos, cam.xmat.reshape(3, 3), noise_std=noise_std,
                              max_points=max_points, rng=rng)


class SuperquadricGenerator:
    """Perception-based generator: depth cloud -> superquadric -> best reachable analytic hand pose.

    ``noise_std`` [m] and ``max_points`` degrade/downsample the cloud (see ``object_point_cloud``); the sampling uses
    ``scene.rng``, a stream the env derives from each episode's seed. ``jac`` is the fit's Jacobian (see
    ``fit_superquadric``).
    """

    name = "superquadric"

    def __init__(self, *, noise_std: float = 0.0, max_points: int | None = None,
                 settings: FitSettings | None = None, table_z: float = C.TABLE_TOP_Z, jac: str = "analytic") -> None:
        self.noise_std, self.max_points, self.table_z, self.jac = noise_std, max_points, table_z, jac
        self.settings = settings or FitSettings()

    def propose(self, scene: GraspScene) -> GraspProposal:
        with Timer() as t:
            try:
                points = scene_cloud(scene, self.name, noise_std=self.noise_std, max_points=self.max_points,
                                     rng=scene.rng)
                sq = fit_superquadric(points, table_z=self.table_z, settings=self.settings, rng=scene.rng,
                                      jac=self.jac)
            except EmptyPointCloud as exc:
                raise NoGraspFound(f"{self.name}: {exc}") from exc
            candidates = grasp_candidates(sq, self.table_z)
            chosen, checked = first_reachable(scene, candidates, sq.center, self.name)
        if chosen is None:
            raise NoGraspFound(f"{self.name}: none of {len(candidates)} candidates on the superquadric of "
                               f"{scene.object.name} (centre {sq.center.round(3).tolist()}) is reachable")
        log.debug("%s: %s grasp, width %.3f m, %d/%d candidates checked, %.2f s", self.name, chosen.kind,
                  chosen.width, checked, len(candidates), t.elapsed)
        extras = {"superquadric": sq.as_dict(), "grasp_kind": chosen.kind, "grasp_type": int(chosen.kind == "top"),
                  "grasp_width": chosen.width, "n_points": len(points), "candidates": len(candidates),
                  "candidates_checked": checked}
        return GraspProposal(position=chosen.position, rotation=chosen.rotation, object_center=sq.center.copy(),
                             score=chosen.score, generator=self.name, elapsed_s=t.elapsed, extras=extras)
