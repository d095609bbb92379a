"""``superquadric``: fit one superquadric to the object's depth cloud and place the hand on it.

The reference planner (spec 4.2) calls robotology's superquadric-lib (Ipopt) for both the fit and the hand pose.
Here the fit is SciPy ``least_squares`` on the radial distance of the points to the superquadric surface, started
from oriented boxes (a gravity-aligned footprint box and a PCA box), with the table plane as a soft constraint: the
camera sees one side of the object only, but the object rests on the table, so the superquadric's lowest point is
pulled onto the table top instead of being left free.

The hand poses are not optimised as in superquadric-lib. They are a handful of analytic candidates on the fitted
shape using the hand geometry ``true_pose`` verified with the scripted demonstrator: top-down pinches (palm down,
fingers along one horizontal axis, both signs) and lateral grasps (palm facing a side face, fingers horizontal).
Candidates are ranked by grasp width (narrower within the hand's span is better) and by approach type (top-down
preferred for low objects, lateral for tall ones) and the best one whose grasp and 10 cm pre-grasp poses pass the
IK reachability check is returned.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial import ConvexHull, QhullError
from scipy.spatial.transform import Rotation

from envs import constants as C
from envs.errors import GpaynError
from envs.grasping.base import GraspProposal, GraspScene, NoGraspFound, Timer, is_reachable
from envs.grasping.true_pose import PALM_ABOVE_TOP, THUMB_BEHIND_EEF, THUMB_CLEARANCE
from envs.perception.pointcloud import EmptyPointCloud, object_point_cloud

log = logging.getLogger(__name__)

EPS_BOUNDS = (0.1, 1.9)
"""Shape exponents: 0.1 is nearly a box, 1 an ellipsoid, 2 a diamond; beyond 2 the shape is not convex."""
MIN_POINTS = 10
RESTING_TOLERANCE = 0.02
"""A cloud whose lowest point is within this of the table [m] belongs to an object resting on it."""


@dataclass(frozen=True)
class Superquadric:
    """A superquadric in the world frame.

    ``rotation`` columns are the local axes; ``axes`` the semi-axes along them [m]; ``eps = (e1, e2)`` the shape
    exponents (e1 along the local z profile, e2 in the local xy cross-section); ``residual`` the RMS radial distance
    of the fitted points to the surface [m].
    """

    center: np.ndarray
    rotation: np.ndarray
    axes: np.ndarray
    eps: np.ndarray
    residual: float = 0.0

    def local(self, points: np.ndarray) -> np.ndarray:
        return (np.asarray(points, dtype=np.float64) - self.center) @ self.rotation

    def inside_outside(self, points: np.ndarray) -> np.ndarray:
        """F < 1 inside, = 1 on the surface, > 1 outside."""
        return _inside_outside(self.local(points), self.axes, self.eps)

    def radial_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance along the ray from the centre (positive outside) [m]."""
        return _radial_distance(self.local(points), self.axes, self.eps)

    def support(self, direction: np.ndarray) -> float:
        """max over the surface of ``direction . (x - center)``: how far the shape reaches along a world direction."""
        return _support(self.rotation.T @ np.asarray(direction, dtype=np.float64), self.axes, self.eps)

    @property
    def top_z(self) -> float:
        return float(self.center[2] + self.support(np.array([0.0, 0.0, 1.0])))

    @property
    def bottom_z(self) -> float:
        return float(self.center[2] - self.support(np.array([0.0, 0.0, -1.0])))

    def sample_surface(self, n: int, rng: np.random.Generator | None = None) -> np.ndarray:
        """World-frame points on the surface from uniformly drawn angles (dense near edges; fine for tests)."""
        rng = rng or np.random.default_rng(0)
        eta = rng.uniform(-np.pi / 2, np.pi / 2, n)
        omega = rng.uniform(-np.pi, np.pi, n)
        e1, e2 = self.eps
        ce = _spow(np.cos(eta), e1)
        local = np.column_stack([self.axes[0] * ce * _spow(np.cos(omega), e2),
                                 self.axes[1] * ce * _spow(np.sin(omega), e2),
                                 self.axes[2] * _spow(np.sin(eta), e1)])
        return local @ self.rotation.T + self.center

    def as_dict(self) -> dict:
        return {"center": self.center.tolist(), "rotation": self.rotation.tolist(), "axes": self.axes.tolist(),
                "eps": self.eps.tolist(), "residual": float(self.residual)}


def _spow(t: np.ndarray, e: float) -> np.ndarray:
    return np.sign(t) * np.abs(t) ** e


def _inside_outside(local: np.ndarray, axes: np.ndarray, eps: np.ndarray) -> np.ndarray:
    e1, e2 = eps
    q = np.abs(local) / axes + 1e-12
    xy = q[:, 0] ** (2.0 / e2) + q[:, 1] ** (2.0 / e2)
    return xy ** (e2 / e1) + q[:, 2] ** (2.0 / e1)


def _radial_distance(local: np.ndarray, axes: np.ndarray, eps: np.ndarray) -> np.ndarray:
    f = _inside_outside(local, axes, eps)
    return np.linalg.norm(local, axis=1) * (1.0 - f ** (-eps[0] / 2.0))


def _support(v: np.ndarray, axes: np.ndarray, eps: np.ndarray) -> float:
    """Support function: the superquadric is the unit ball of nested p-norms (p = 2/e), so its support function is
    the dual nested norm with q = 2 / (2 - e)."""
    e1, e2 = eps
    q1, q2 = 2.0 / (2.0 - e1), 2.0 / (2.0 - e2)
    w = np.abs(np.asarray(v) * axes)
    s = max(w.max(), 1e-12)  # scale out to avoid overflow for large q
    w = w / s
    inner = (w[0] ** q2 + w[1] ** q2) ** (1.0 / q2)
    return float(s * (inner ** q1 + w[2] ** q1) ** (1.0 / q1))


# --- fitting -------------------------------------------------------------------------------------------------------

def _voxel_downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    """One point (the mean) per occupied voxel, so densely imaged faces do not outweigh oblique ones."""
    keys = np.floor(points / voxel).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    sums = np.zeros((len(counts), 3))
    np.add.at(sums, inverse, points)
    return sums / counts[:, None]


def _min_area_rectangle(xy: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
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
    center_xy, angle, half_xy = _min_area_rectangle(points[:, :2])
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


def _soft_l1(r: np.ndarray, scale: float) -> np.ndarray:
    """Residuals whose squares are the soft-L1 loss: quadratic below ``scale``, linear above (outlier tolerant)."""
    z = r / scale
    return np.sign(r) * scale * np.sqrt(2.0 * (np.sqrt(1.0 + z * z) - 1.0))


def _fit_from(points: np.ndarray, center0: np.ndarray, rot0: np.ndarray, axes0: np.ndarray, table_z: float | None,
              resting: bool, robust_scale: float, size_prior: float) -> tuple[Superquadric, float]:
    span = float(np.ptp(points, axis=0).max())
    a_lo, a_hi = 1e-3, max(span, 0.01) * 1.5
    x0 = np.concatenate([center0, np.zeros(3), np.clip(axes0, a_lo * 2, a_hi * 0.99), [0.5, 0.5]])
    lo = np.concatenate([center0 - span, -np.full(3, np.pi), np.full(3, a_lo), np.full(2, EPS_BOUNDS[0])])
    hi = np.concatenate([center0 + span, np.full(3, np.pi), np.full(3, a_hi), np.full(2, EPS_BOUNDS[1])])
    x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
    n = len(points)
    table_weight = np.sqrt(n) * 0.5
    prior_weight = np.sqrt(n) * size_prior
    down = np.array([0.0, 0.0, -1.0])
    top_z = float(np.quantile(points[:, 2], 0.995))

    def unpack(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return x[:3], rot0 @ Rotation.from_rotvec(x[3:6]).as_matrix(), x[6:9], x[9:11]

    def residuals(x: np.ndarray) -> np.ndarray:
        c, R, a, e = unpack(x)
        r = _soft_l1(_radial_distance((points - c) @ R, a, e), robust_scale)
        extra = [prior_weight * a.sum()]
        if table_z is not None:
            gap = c[2] - _support(R.T @ down, a, e) - table_z
            if resting:
                # Resting object: span exactly from the table to the top of the cloud.
                extra += [table_weight * gap, table_weight * (c[2] + _support(R.T @ -down, a, e) - top_z)]
            else:
                extra.append(table_weight * min(gap, 0.0))  # only forbid going through the table
        return np.append(r, extra)

    sol = least_squares(residuals, x0, bounds=(lo, hi), x_scale="jac", max_nfev=200, xtol=1e-8, ftol=1e-8)
    c, R, a, e = unpack(sol.x)
    rms = float(np.sqrt(np.mean(_radial_distance((points - c) @ R, a, e) ** 2)))
    return Superquadric(c.copy(), R, a.copy(), e.copy(), rms), float(sol.cost)


def fit_superquadric(points: np.ndarray, *, table_z: float | None = C.TABLE_TOP_Z, voxel: float = 0.004,
                     max_points: int = 600, robust_scale: float = 0.003, size_prior: float = 0.05,
                     rng: np.random.Generator | None = None) -> Superquadric:
    """Least-squares superquadric through a (partial) object cloud (N, 3) in the world frame.

    ``table_z`` is the supporting plane's height (None: free-floating cloud). If the cloud reaches within
    ``RESTING_TOLERANCE`` of it, the superquadric's lowest point is pulled onto it; otherwise it is only kept above it.
    The cloud is voxel-downsampled (``voxel`` [m]) and capped at ``max_points`` for speed and even weighting.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    points = points[np.isfinite(points).all(axis=1)]
    if len(points) < MIN_POINTS:
        raise EmptyPointCloud(f"need at least {MIN_POINTS} points to fit a superquadric, got {len(points)}")
    pts = _voxel_downsample(points, voxel) if voxel > 0 else points
    if len(pts) < MIN_POINTS:
        pts = points
    if len(pts) > max_points:
        rng = rng or np.random.default_rng(0)
        pts = pts[rng.choice(len(pts), size=max_points, replace=False)]
    resting = table_z is not None and points[:, 2].min() < table_z + RESTING_TOLERANCE
    inits = [_upright_box(pts, table_z), _pca_box(pts)]
    best: tuple[Superquadric, float] | None = None
    for center0, rot0, axes0 in inits:
        fit = _fit_from(pts, center0, rot0, axes0, table_z, resting, robust_scale, size_prior)
        if best is None or fit[1] < best[1]:
            best = fit
    assert best is not None
    return best[0]
