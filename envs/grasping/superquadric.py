"""``superquadric``: fit one superquadric to the object's depth cloud and place the hand on it.

The reference planner (spec 4.2) calls robotology's superquadric-lib (Ipopt) for both the fit and the hand pose.
Here the fit is SciPy ``least_squares`` on the radial distance of the points to the surface, with terms for what a
single view leaves open: the camera sees one side of the object, so

- a resting object (cloud reaching the table) is fitted upright, turning about the vertical only, spanning from the
  table top to the top of the cloud, started from the cloud's footprint rectangle;
- each semi-axis may not reach past the cloud's own extent along that axis (otherwise the unseen side is free to
  grow), and points outside the surface weigh more than points inside (the fit encloses the cloud);
- a soft-L1 loss keeps caps and handles from dragging the fit.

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
from envs.grasping.base import GraspProposal, GraspScene, NoGraspFound, Timer, first_reachable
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


def _soft_l1(r: np.ndarray, scale: float) -> np.ndarray:
    """Residuals whose squares are the soft-L1 loss: quadratic below ``scale``, linear above (outlier tolerant)."""
    z = r / scale
    return np.sign(r) * scale * np.sqrt(2.0 * (np.sqrt(1.0 + z * z) - 1.0))


@dataclass(frozen=True)
class FitSettings:
    """Weights of the fit's terms (defaults tuned on the proxies' renders and the YCB meshes)."""

    voxel: float = 0.004
    """Voxel size of the downsampling [m]: one point per voxel, so densely imaged faces do not outweigh the rest."""
    max_points: int = 600
    robust_scale: float = 0.003
    """Soft-L1 scale [m]: radial distances beyond it count linearly (caps, handles, segmentation bleed)."""
    outside_weight: float = 3.0
    """Points outside the surface count this much more than points inside: the fit encloses the points."""
    extent_weight: float = 1.0
    """Keeps each semi-axis within the cloud's own extent along that axis, which a partial view leaves open."""
    extent_tolerance: float = 0.002
    size_prior: float = 0.01
    """Small pull towards smaller semi-axes, to break ties along directions the cloud does not constrain."""
    table_weight: float = 0.5


def _axis_variants(init: tuple[np.ndarray, np.ndarray, np.ndarray]) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The box with each of its axes as the superquadric's local z (the e1 profile axis): e.g. a standing cylinder
    wants z vertical, a lying one z along its footprint; the fit does not swap axes by itself."""
    center, rot, axes = init
    return [(center, rot[:, perm], axes[perm]) for perm in ([0, 1, 2], [1, 2, 0], [2, 0, 1])]


def _fit_from(points: np.ndarray, init: tuple[np.ndarray, np.ndarray, np.ndarray], table_z: float | None,
              resting: bool, cfg: FitSettings) -> tuple[Superquadric, float]:
    """One least-squares run. A resting object only turns about the vertical (it lies on a face); otherwise the
    rotation is free. Parameters: centre (3), rotation (1 yaw or 3 rotation-vector), semi-axes (3), exponents (2)."""
    center0, rot0, axes0 = init
    n_rot = 1 if resting else 3
    span = float(np.ptp(points, axis=0).max())
    a_lo, a_hi = 1e-3, max(span, 0.01) * 1.5
    x0 = np.concatenate([center0, np.zeros(n_rot), np.clip(axes0, a_lo * 2, a_hi * 0.99), [0.5, 0.5]])
    lo = np.concatenate([center0 - span, -np.full(n_rot, np.pi), np.full(3, a_lo), np.full(2, EPS_BOUNDS[0])])
    hi = np.concatenate([center0 + span, np.full(n_rot, np.pi), np.full(3, a_hi), np.full(2, EPS_BOUNDS[1])])
    x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
    root_n = np.sqrt(len(points))
    up = np.array([0.0, 0.0, 1.0])
    top_z = float(np.quantile(points[:, 2], 0.995))

    def unpack(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        if resting:
            rot = Rotation.from_euler("z", x[3]).as_matrix() @ rot0
        else:
            rot = rot0 @ Rotation.from_rotvec(x[3:6]).as_matrix()
        return x[:3], rot, x[3 + n_rot:6 + n_rot], x[6 + n_rot:8 + n_rot]

    def residuals(x: np.ndarray) -> np.ndarray:
        c, R, a, e = unpack(x)
        local = (points - c) @ R
        d = _radial_distance(local, a, e)
        r = _soft_l1(np.where(d > 0.0, cfg.outside_weight * d, d), cfg.robust_scale)
        # The superquadric reaches exactly a_i along its axis i: it may not reach past the cloud there.
        hi_ext, lo_ext = local.max(axis=0), -local.min(axis=0)
        over = np.maximum(0.0, np.concatenate([a - hi_ext, a - lo_ext]) - cfg.extent_tolerance)
        extra = [cfg.extent_weight * root_n * over, [cfg.size_prior * root_n * a.sum()]]
        if table_z is not None:
            gap = c[2] - _support(R.T @ -up, a, e) - table_z
            if resting:
                # Resting object: span from the table to the top of the cloud.
                top = c[2] + _support(R.T @ up, a, e) - top_z
                extra.append(cfg.table_weight * root_n * np.array([gap, top]))
            else:
                extra.append([cfg.table_weight * root_n * min(gap, 0.0)])  # only forbid going through the table
        return np.concatenate([r, *extra])

    sol = least_squares(residuals, x0, bounds=(lo, hi), x_scale="jac", max_nfev=100, xtol=1e-8, ftol=1e-8)
    c, R, a, e = unpack(sol.x)
    rms = float(np.sqrt(np.mean(_radial_distance((points - c) @ R, a, e) ** 2)))
    return Superquadric(c.copy(), R, a.copy(), e.copy(), rms), float(sol.cost)


def fit_superquadric(points: np.ndarray, *, table_z: float | None = C.TABLE_TOP_Z,
                     settings: FitSettings | None = None, rng: np.random.Generator | None = None) -> Superquadric:
    """Least-squares superquadric through a (partial) object cloud (N, 3) in the world frame.

    ``table_z`` is the supporting plane's height (None: free-floating cloud). If the cloud reaches within
    ``RESTING_TOLERANCE`` of it, the superquadric spans from the table to the top of the cloud; otherwise it is only
    kept above the table. A resting object is fitted upright (turning about the vertical only) from its footprint
    box; a free cloud from the footprint box and its PCA box. Each box axis is tried as the profile axis and the
    run with the lowest cost is kept.
    """
    cfg = settings or FitSettings()
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    points = points[np.isfinite(points).all(axis=1)]
    if len(points) < MIN_POINTS:
        raise EmptyPointCloud(f"need at least {MIN_POINTS} points to fit a superquadric, got {len(points)}")
    pts = _voxel_downsample(points, cfg.voxel) if cfg.voxel > 0 else points
    if len(pts) < MIN_POINTS:
        pts = points
    if len(pts) > cfg.max_points:
        rng = rng or np.random.default_rng(0)
        pts = pts[rng.choice(len(pts), size=cfg.max_points, replace=False)]
    resting = table_z is not None and points[:, 2].min() < table_z + RESTING_TOLERANCE
    best: tuple[Superquadric, float] | None = None
    upright = _upright_box(pts, table_z)
    inits = _axis_variants(upright) if resting else _axis_variants(upright) + _axis_variants(_pca_box(pts))
    for init in inits:
        fit = _fit_from(pts, init, table_z, resting, cfg)
        if best is None or fit[1] < best[1]:
            best = fit
    assert best is not None
    return best[0]


# --- hand poses on the superquadric --------------------------------------------------------------------------------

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
    ``scene.rng``, a stream the env derives from each episode's seed.
    """

    name = "superquadric"

    def __init__(self, *, noise_std: float = 0.0, max_points: int | None = None,
                 settings: FitSettings | None = None, table_z: float = C.TABLE_TOP_Z) -> None:
        self.noise_std, self.max_points, self.table_z = noise_std, max_points, table_z
        self.settings = settings or FitSettings()

    def propose(self, scene: GraspScene) -> GraspProposal:
        with Timer() as t:
            try:
                points = scene_cloud(scene, self.name, noise_std=self.noise_std, max_points=self.max_points,
                                     rng=scene.rng)
                sq = fit_superquadric(points, table_z=self.table_z, settings=self.settings, rng=scene.rng)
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
