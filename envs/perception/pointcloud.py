"""Segmented object point cloud from the head camera's depth image, in world coordinates.

The grasp generators see the object only through this cloud (as the reference planners do, spec 4.1), so the
noise and downsampling options here are how a user makes perception harder or cheaper. Unlike the reference, the
cloud stays in the world frame (no shift to the iCub root frame) because every consumer here works in world
coordinates.
"""

from __future__ import annotations

import numpy as np

from envs.errors import GpaynError
from envs.perception.camera import pixels_to_points


class EmptyPointCloud(GpaynError):  # noqa: N818 - name mirrors NoGraspFound
    """The object mask selected no valid depth pixels (object out of view, occluded, or not rendered)."""


def object_point_cloud(depth: np.ndarray, mask: np.ndarray, cam_pos: np.ndarray, cam_rot: np.ndarray, *,
                       noise_std: float = 0.0, max_points: int | None = None,
                       rng: np.random.Generator | None = None) -> np.ndarray:
    """World-frame points (N, 3) of the masked, finite, positive depth pixels.

    ``noise_std`` [m] adds isotropic Gaussian noise to every point; ``max_points`` keeps a uniform random subset.
    Raises ``EmptyPointCloud`` when no pixel survives, so callers can resample the scene instead of fitting nothing.
    """
    depth = np.asarray(depth)
    mask = np.asarray(mask, dtype=bool)
    if depth.shape != mask.shape:
        raise ValueError(f"depth {depth.shape} and mask {mask.shape} differ in shape")
    # Only the masked pixels are converted and tested (the object covers a few % of the image); the points and
    # their order are those of depth_to_points on the float64 depth and the mask of valid pixels.
    rows, cols = np.nonzero(mask)
    z = depth[rows, cols].astype(np.float64)
    valid = np.isfinite(z) & (z > 0.0)
    if not valid.all():
        rows, cols, z = rows[valid], cols[valid], z[valid]
    if not len(z):
        raise EmptyPointCloud(f"the object mask has no valid depth pixels ({len(valid)} masked pixels)")
    points = pixels_to_points(rows, cols, z, depth.shape, np.asarray(cam_pos, dtype=np.float64),
                              np.asarray(cam_rot, dtype=np.float64))
    if rng is None:
        rng = np.random.default_rng()
    if max_points is not None and len(points) > max_points:
        points = points[rng.choice(len(points), size=max_points, replace=False)]
    if noise_std > 0.0:
        points = points + rng.normal(0.0, noise_std, size=points.shape)
    return points
