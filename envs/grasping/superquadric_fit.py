"""Fit one superquadric to a (partial) object cloud: SciPy ``least_squares`` from a few initial boxes.

The reference planner (spec 4.2) fits with robotology's superquadric-lib (Ipopt). Here the residual is the radial
distance of the points to the surface, with terms for what a single view leaves open: the camera sees one side of
the object, so

- a resting object (cloud reaching the table) is fitted upright, turning about the vertical only, spanning from the
  table top to the top of the cloud, started from the cloud's footprint rectangle;
- each semi-axis may not reach past the cloud's own extent along that axis (otherwise the unseen side is free to
  grow), and points outside the surface weigh more than points inside (the fit encloses the cloud);
- a soft-L1 loss keeps caps and handles from dragging the fit.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial import ConvexHull, QhullError
from scipy.spatial.transform import Rotation

from envs import constants as C
from envs.grasping.superquadric_residuals import FitProblem, FitSettings
from envs.grasping.superquadric_shape import EPS_BOUNDS, Superquadric, local_radial_distance
from envs.perception.pointcloud import EmptyPointCloud

MIN_POINTS = 10
RESTING_TOLERANCE = 0.02
"""A cloud whose lowest point is within this of the table [m] belongs to an object resting on it."""

_DENSE_VOXELS = 1 << 22
"""Largest voxel grid over the cloud's bounding box that is counted densely; wider clouds are sorted instead."""


def _voxel_downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    """One point (the mean) per occupied voxel, so densely imaged faces do not outweigh oblique ones.

    The voxels come out in the lexicographic order of their integer coordinates (that of ``np.unique(..., axis=0)``),
    the sums in point order: an object's cloud is counted on the dense grid over its bounding box.
    """
    keys = np.floor(points / voxel).astype(np.int64)
    lo = np.array([keys[:, 0].min(), keys[:, 1].min(), keys[:, 2].min()])
    dims = np.array([keys[:, 0].max(), keys[:, 1].max(), keys[:, 2].max()]) - lo + 1
    if float(dims[0]) * float(dims[1]) * float(dims[2]) <= _DENSE_VOXELS:
        keys -= lo
        flat = (keys[:, 0] * dims[1] + keys[:, 1]) * dims[2] + keys[:, 2]
        size = int(dims[0] * dims[1] * dims[2])
        counts = np.bincount(flat, minlength=size)
        occupied = np.flatnonzero(counts)
        counts = counts[occupied]
        sums = np.column_stack([np.bincount(flat, weights=points[:, k], minlength=size)[occupied] for k in range(3)])
    else:
        _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
        inverse = inverse.ravel()
        sums = np.column_stack([np.bincount(inverse, weights=points[:, k], minlength=len(counts)) for k in range(3)])
    return sums / counts[:, None]


def footprint_rectangle(xy: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
    """Centre (2), angle [rad] of the first side and half-sizes (2) of the smallest rectangle around 2D points."""
    try:
        hull = xy[ConvexHull(xy).vertices]
    except (QhullError, ValueError):
        hull = xy
    best = None
    edges = np.diff(np.vstack([hull, hull[:1]]), axis=0)
    for angle in np.unique(np.round(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), np.pi / 2), 9)):
        c, s = np.cos(angle), np.sin(angle)
        proj = hull @ np.array([[c, -s], [s, c]])
        lo, hi = proj.min(axis=0), proj.max(axis=0)
        area = float(np.prod(hi - lo))
        if best is None or area < best[0]:
            mid = (lo + hi) / 2.0
            best = (area, np.array([c * mid[0] - s * mid[1], s * mid[0] + c * mid[1]]), float(angle), (hi - lo) / 2.0)
    assert best is not None
    return best[1], best[2], best[3]


def _upright_box(points: np.ndarray, table_z: float | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gravity-aligned box: footprint rectangle of the xy projection, from the table (if resting) to the top."""
    center_xy, angle, half_xy = footprint_rectangle(points[:, :2])
    zlo, zhi = points[:, 2].min(), points[:, 2].max()
    if table_z is not None and zlo < table_z + RESTING_TOLERANCE:
        zlo = table_z
    center = np.array([center_xy[0], center_xy[1], (zlo + zhi) / 2.0])
    rot = Rotation.from_euler("z", angle).as_matrix()
    return center, rot, np.array([half_xy[0], half_xy[1], (zhi - zlo) / 2.0])


def _pca_box(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    mean = points.mean(axis=0)
    _, vecs = np.linalg.eigh(np.cov((points - mean).T))
    rot = vecs[:, ::-1].copy()
    if np.linalg.det(rot) < 0:
        rot[:, 2] *= -1
    proj = (points - mean) @ rot
    lo, hi = proj.min(axis=0), proj.max(axis=0)
    return mean + rot @ ((lo + hi) / 2.0), rot, (hi - lo) / 2.0


def _axis_variants(init: tuple[np.ndarray, np.ndarray, np.ndarray]) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The box with each of its axes as the superquadric's local z (the e1 profile axis): e.g. a standing cylinder
    wants z vertical, a lying one z along its footprint; the fit does not swap axes by itself."""
    center, rot, axes = init
    return [(center, rot[:, perm], axes[perm]) for perm in ([0, 1, 2], [1, 2, 0], [2, 0, 1])]


def _fit_from(points_h: np.ndarray, span: float, init: tuple[np.ndarray, np.ndarray, np.ndarray],
              table_z: float | None, resting: bool, cfg: FitSettings, top_z: float,
              jac: str = "analytic") -> tuple[FitProblem, np.ndarray, float]:
    """One least-squares run from ``init`` on the points in homogeneous coordinates (4, n) whose largest extent is
    ``span``: the problem, its solution and cost. A resting object only turns about the vertical (it lies on a
    face); otherwise the rotation is free. ``jac="2-point"`` (or another SciPy ``jac`` string) fits with SciPy's
    finite-difference Jacobian instead of the analytic one, as a reference."""
    center0, rot0, axes0 = init
    problem = FitProblem(points_h, rot0, table_z, resting, top_z, cfg)
    n_rot = problem.n_rot
    a_lo, a_hi = 1e-3, max(span, 0.01) * 1.5
    x0 = np.concatenate([center0, np.zeros(n_rot), np.clip(axes0, a_lo * 2, a_hi * 0.99), [0.5, 0.5]])
    lo = np.concatenate([center0 - span, -np.full(n_rot, np.pi), np.full(3, a_lo), np.full(2, EPS_BOUNDS[0])])
    hi = np.concatenate([center0 + span, np.full(n_rot, np.pi), np.full(3, a_hi), np.full(2, EPS_BOUNDS[1])])
    x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
    sol = least_squares(problem.residuals, x0, jac=problem.jacobian if jac == "analytic" else jac,
                        bounds=(lo, hi), x_scale="jac", max_nfev=100, xtol=1e-8, ftol=1e-8)
    return problem, sol.x, float(sol.cost)


def fit_superquadric(points: np.ndarray, *, table_z: float | None = C.TABLE_TOP_Z,
                     settings: FitSettings | None = None, rng: np.random.Generator | None = None,
                     jac: str = "analytic") -> Superquadric:
    """Least-squares superquadric through a (partial) object cloud (N, 3) in the world frame.

    ``table_z`` is the supporting plane's height (None: free-floating cloud). If the cloud reaches within
    ``RESTING_TOLERANCE`` of it, the superquadric spans from the table to the top of the cloud; otherwise it is only
    kept above the table. A resting object is fitted upright (turning about the vertical only) from its footprint
    box; a free cloud from the footprint box and its PCA box. Each box axis is tried as the profile axis and the
    run with the lowest cost is kept. ``jac`` is the residuals' Jacobian: ``"analytic"``, or a SciPy
    finite-difference scheme (``"2-point"``) as the slower reference the analytic one is tested against.
    """
    cfg = settings or FitSettings()
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    finite = np.isfinite(points)
    if not finite.all():
        points = points[finite.all(axis=1)]
    if len(points) < MIN_POINTS:
        raise EmptyPointCloud(f"need at least {MIN_POINTS} points to fit a superquadric, got {len(points)}")
    pts = _voxel_downsample(points, cfg.voxel) if cfg.voxel > 0 else points
    if len(pts) < MIN_POINTS:
        pts = points
    if len(pts) > cfg.max_points:
        rng = rng or np.random.default_rng(0)
        pts = pts[rng.choice(len(pts), size=cfg.max_points, replace=False)]
    resting = table_z is not None and points[:, 2].min() < table_z + RESTING_TOLERANCE
    top_z = float(np.quantile(pts[:, 2], 0.995))
    points_h = np.vstack([pts.T, np.ones(len(pts))])  # shared by all the runs
    span = float(np.ptp(pts, axis=0).max())
    upright = _upright_box(pts, table_z)
    inits = _axis_variants(upright) if resting else _axis_variants(upright) + _axis_variants(_pca_box(pts))
    best: tuple[FitProblem, np.ndarray, float] | None = None
    for init in inits:
        fit = _fit_from(points_h, span, init, table_z, resting, cfg, top_z, jac)
        if best is None or fit[2] < best[2]:
            best = fit
    assert best is not None
    c, rot, _, a, e = best[0].unpack(best[1])
    rms = float(np.sqrt(np.mean(local_radial_distance((pts - c) @ rot, a, e) ** 2)))
    return Superquadric(c.copy(), rot, a.copy(), e.copy(), rms)
