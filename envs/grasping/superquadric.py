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
import math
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
    the dual nested norm with q = 2 / (2 - e). (Scalar arithmetic: the fit calls it at every evaluation.)"""
    e1, e2 = float(eps[0]), float(eps[1])
    q1, q2 = 2.0 / (2.0 - e1), 2.0 / (2.0 - e2)
    w0, w1, w2 = (abs(float(t)) for t in np.asarray(v) * axes)
    s = max(w0, w1, w2, 1e-12)  # scale out to avoid overflow for large q
    w0, w1, w2 = w0 / s, w1 / s, w2 / s
    inner = (w0**q2 + w1**q2) ** (1.0 / q2)
    return s * (inner**q1 + w2**q1) ** (1.0 / q1)


# --- fitting -------------------------------------------------------------------------------------------------------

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


def _rotvec_matrix(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation matrix of a rotation vector and its right Jacobian ``J``: ``R(v + dv) ~ R(v) Exp(J dv)``."""
    x, y, z = float(v[0]), float(v[1]), float(v[2])
    theta2 = x * x + y * y + z * z
    theta = math.sqrt(theta2)
    if theta < 1e-4:  # series of the coefficients below
        s, c, t = 1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0, 1.0 / 6.0 - theta2 / 120.0
    else:
        sin = math.sin(theta)
        s, c, t = sin / theta, (1.0 - math.cos(theta)) / theta2, (theta - sin) / (theta2 * theta)
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    k2 = k @ k
    eye = np.eye(3)
    return eye + s * k + c * k2, eye - c * k + t * k2


def _xlogx(x: float) -> float:
    return x * math.log(x) if x > 0.0 else 0.0


def _support_grad(v: np.ndarray, axes: np.ndarray, eps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gradients of ``_support(v, axes, eps)`` with respect to ``v``, ``axes`` and ``eps``."""
    e1, e2 = float(eps[0]), float(eps[1])
    q1, q2 = 2.0 / (2.0 - e1), 2.0 / (2.0 - e2)
    v0, v1, v2 = float(v[0]), float(v[1]), float(v[2])
    a0, a1, a2 = float(axes[0]), float(axes[1]), float(axes[2])
    w0, w1, w2 = abs(v0 * a0), abs(v1 * a1), abs(v2 * a2)
    s = max(w0, w1, w2, 1e-12)
    w0, w1, w2 = w0 / s, w1 / s, w2 / s
    u = w0**q2 + w1**q2
    inner = u ** (1.0 / q2)
    t = inner**q1 + w2**q1
    sup = t ** (1.0 / q1)  # of the scaled w: the support is homogeneous of degree 1 in w
    # dS/dw is homogeneous of degree 0: the same for the scaled w.
    d_inner = (inner / sup) ** (q1 - 1.0)
    dw2 = (w2 / sup) ** (q1 - 1.0)
    if inner > 0.0:
        dw0, dw1 = d_inner * (w0 / inner) ** (q2 - 1.0), d_inner * (w1 / inner) ** (q2 - 1.0)
        d_inner_dq2 = inner * (-math.log(u) / q2**2 + (_xlogx(w0**q2) + _xlogx(w1**q2)) / (q2 * q2 * u))
    else:
        dw0 = dw1 = d_inner_dq2 = 0.0
    # dS/dq from the logarithmic derivatives, then dq/de = 2 / (2 - e)^2.
    ds_dq1 = sup * (-math.log(t) / q1**2 + (_xlogx(inner**q1) + _xlogx(w2**q1)) / (q1 * q1 * t))
    ds_dv = np.array([math.copysign(dw0 * a0, v0) if v0 else 0.0, math.copysign(dw1 * a1, v1) if v1 else 0.0,
                      math.copysign(dw2 * a2, v2) if v2 else 0.0])
    ds_da = np.array([dw0 * abs(v0), dw1 * abs(v1), dw2 * abs(v2)])
    ds_de = np.array([s * ds_dq1 * 2.0 / (2.0 - e1) ** 2, s * d_inner * d_inner_dq2 * 2.0 / (2.0 - e2) ** 2])
    return ds_dv, ds_da, ds_de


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


def _cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Column-wise cross product of two (3, n) arrays (``np.cross`` on rows is slower on these small arrays)."""
    out = np.empty_like(a)
    np.multiply(a[1], b[2], out=out[0])
    out[0] -= a[2] * b[1]
    np.multiply(a[2], b[0], out=out[1])
    out[1] -= a[0] * b[2]
    np.multiply(a[0], b[1], out=out[2])
    out[2] -= a[1] * b[0]
    return out


class _FitProblem:
    """The residuals of one least-squares run and their analytic Jacobian (``residuals``, ``jacobian``).

    Parameters ``x``: centre (3), rotation (1 yaw about the world vertical for a resting object, applied before
    ``rot0``; otherwise a 3 rotation vector applied after it), semi-axes (3), exponents (2). Residuals: the weighted
    soft-L1 radial distance of each point, the 6 extent terms, the size prior and the table terms (2 if resting, 1
    if only kept above the table, none without a table).

    Rotation derivatives: ``R^T dR/dtheta_m = [w_m]x`` (the skew matrix of ``w_m``), with ``w = R^T z`` for the yaw
    and the columns of the rotation vector's right Jacobian otherwise. So a point's local coordinates
    ``L = R^T (p - c)`` move by ``dL/dtheta_m = L x w_m``, the local vertical ``v = R^T z`` by ``v x w_m``. Arrays
    over the points are (3, n), so that each coordinate is one contiguous row; the points are kept in homogeneous
    coordinates (4, n) so that one small matrix product moves them to the local frame.
    """

    def __init__(self, points_h: np.ndarray, rot0: np.ndarray, table_z: float | None, resting: bool,
                 top_z: float, cfg: FitSettings) -> None:
        self.points_h, self.rot0, self.table_z, self.resting, self.top_z, self.cfg = (points_h, rot0, table_z,
                                                                                       resting, top_z, cfg)
        self.n_rot = 1 if resting else 3
        self.root_n = math.sqrt(points_h.shape[1])
        self.n_extra = 7 + (0 if table_z is None else 2 if resting else 1)
        self._x: np.ndarray | None = None
        self._state: tuple = ()

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Centre, rotation, rotation derivative axes ``w`` (3, n_rot), semi-axes, exponents."""
        if self.resting:
            c, s = math.cos(x[3]), math.sin(x[3])
            rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ self.rot0
            w = rot[2][:, None]
        else:
            rv, w = _rotvec_matrix(x[3:6])
            rot = self.rot0 @ rv
        n = self.n_rot
        return x[:3], rot, w, x[3 + n:6 + n], x[6 + n:8 + n]

    def _evaluate(self, x: np.ndarray) -> tuple:
        if self._x is not None and (x == self._x).all():
            return self._state
        cfg = self.cfg
        c, rot, w, a, e = self.unpack(x)
        e1, e2 = float(e[0]), float(e[1])
        to_local = np.empty((3, 4))
        to_local[:, :3] = rot.T
        to_local[:, 3] = -(rot.T @ c)
        local = to_local @ self.points_h
        # The radial distance of _radial_distance, through logarithms that the Jacobian reuses.
        to_local /= a[:, None]
        q = np.abs(to_local @ self.points_h)
        q += 1e-12
        log_q = np.log(q)
        log_q_xy = log_q[:2] * (2.0 / e2)
        q_xy = np.exp(log_q_xy)
        xy = q_xy[0] + q_xy[1]
        log_xy = np.log(xy)
        log_f_xy = log_xy * (e2 / e1)
        f_xy = np.exp(log_f_xy)
        log_f_z = log_q[2] * (2.0 / e1)
        f_z = np.exp(log_f_z)
        f = f_xy + f_z
        log_f = np.log(f)
        g = np.exp(log_f * (-e1 / 2.0))
        norm = local * local
        norm = norm[0] + norm[1] + norm[2]
        np.sqrt(norm, out=norm)
        d = norm - norm * g
        weight = np.where(d > 0.0, cfg.outside_weight, 1.0)
        # Soft-L1 of the weighted distance u: a residual whose square is 2 scale^2 (h - 1), h = sqrt(1 + (u/scale)^2),
        # quadratic below the scale and linear above (outlier tolerant); u sqrt(2 / (h + 1)) has no cancellation.
        u = weight * d
        h = u * (1.0 / cfg.robust_scale)
        h *= h
        h += 1.0
        np.sqrt(h, out=h)
        n = len(u)
        res = np.empty(n + self.n_extra)
        r = res[:n]
        np.add(h, 1.0, out=r)
        np.divide(2.0, r, out=r)
        np.sqrt(r, out=r)
        r *= u
        # The superquadric reaches exactly a_i along its axis i: it may not reach past the cloud there.
        over = res[n:n + 6]
        np.subtract(a, local.max(axis=1), out=over[:3])
        np.add(a, local.min(axis=1), out=over[3:])
        over -= cfg.extent_tolerance
        np.maximum(over, 0.0, out=over)
        over *= cfg.extent_weight * self.root_n
        res[n + 6] = cfg.size_prior * self.root_n * (a[0] + a[1] + a[2])
        if self.table_z is not None:
            sup = _support(rot[2], a, e)  # the support along R^T z, the same along -R^T z
            gap = float(c[2]) - sup - self.table_z
            if self.resting:
                # Resting object: span from the table to the top of the cloud.
                res[n + 7] = cfg.table_weight * self.root_n * gap
                res[n + 8] = cfg.table_weight * self.root_n * (float(c[2]) + sup - self.top_z)
            else:
                res[n + 7] = cfg.table_weight * self.root_n * min(gap, 0.0)  # only forbid going through the table
        self._x = x.copy()
        self._state = (res, rot, w, a, e, local, q, log_q_xy, q_xy, xy, log_xy, log_f_xy, f_xy, log_f_z, f_z, f,
                       log_f, g, norm, weight, h)
        return self._state

    def residuals(self, x: np.ndarray) -> np.ndarray:
        return self._evaluate(x)[0]

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        (res, rot, w, a, e, local, q, log_q_xy, q_xy, xy, log_xy, log_f_xy, f_xy, log_f_z, f_z, f, log_f, g, norm,
         weight, h) = self._evaluate(x)
        cfg, n, n_rot = self.cfg, local.shape[1], self.n_rot
        ia, ie = 3 + n_rot, 6 + n_rot  # first semi-axis, first exponent parameter
        e1 = float(e[0])
        jac_t = np.zeros((8 + n_rot, len(res)))  # transposed: one row per parameter
        jr = jac_t[:, :n]
        # Radial rows: r = soft_l1(weight d), d = |L| (1 - F^(-e1/2)), F = f_xy + f_z = xy^(e2/e1) + q_z^(2/e1),
        # xy = q_x^(2/e2) + q_y^(2/e2), q = |L| / a.
        slope = h + 1.0
        slope *= 0.5
        np.sqrt(slope, out=slope)
        slope *= weight
        slope /= h  # dr/dd
        k = norm * g
        k *= slope
        k *= e1 / 2.0
        k /= f  # dr/dF
        m = np.empty_like(q)  # dr/dq_j q_j
        np.multiply(q_xy, k * ((2.0 / e1) * f_xy / xy), out=m[:2])
        np.multiply(f_z, k * (2.0 / e1), out=m[2])
        inv_a = np.diag(1.0 / a)
        jr[ia:ie] = -inv_a @ m  # dq_j/da_j = -q_j / a_j
        m /= q
        dr_dl = inv_a @ np.copysign(m, local)  # dq_j/dL_j = sign(L_j) / a_j
        t = (1.0 - g) * slope
        t /= np.maximum(norm, 1e-300)
        dr_dl += local * t  # d|L|/dL = L / |L|
        grad_world = rot @ dr_dl  # dr/dp = -dr/dc
        np.negative(grad_world, out=jr[:3])
        diff = rot @ local  # p - c
        if self.resting:  # dr/dtheta = dr/dp . (p - c) x z
            np.multiply(grad_world[0], diff[1], out=jr[3])
            jr[3] -= grad_world[1] * diff[0]
        else:  # dr/dtheta_m = dr/dp . (p - c) x (R w_m)
            jr[3:ia] = (rot @ w).T @ _cross_rows(grad_world, diff)
        # dd/de1 = |L| F^(-e1/2) (log F - e1 dF/de1 / F) / 2 with e1 dF/de1 = -(f_xy log f_xy + f_z log f_z);
        # dF/de2 = f_xy (log xy - (q_x^(2/e2) log q_x^(2/e2) + q_y^(2/e2) log q_y^(2/e2)) / xy) / e1.
        t1 = f * log_f
        t1 -= f_xy * log_f_xy
        t1 -= f_z * log_f_z
        np.multiply(t1, k * (1.0 / e1), out=jr[ie])
        t2 = q_xy[0] * log_q_xy[0]
        t2 += q_xy[1] * log_q_xy[1]
        t2 /= xy
        np.subtract(log_xy, t2, out=jr[ie + 1])
        jr[ie + 1] *= k * f_xy * (1.0 / e1)
        # Extent terms: a_j - max_i L_ji and a_j + min_i L_ji, where positive (dL_ji/dtheta_m = (L_i x w_m)_j).
        scale = cfg.extent_weight * self.root_n
        for row in np.flatnonzero(res[n:n + 6] > 0.0):
            j, sign = row % 3, (-1.0 if row < 3 else 1.0)
            point = local[:, local[j].argmax() if row < 3 else local[j].argmin()]
            col = jac_t[:, n + row]
            col[:3] = -sign * scale * rot[:, j]
            j1, j2 = (j + 1) % 3, (j + 2) % 3  # (L x w)_j = L_j1 w_j2 - L_j2 w_j1
            col[3:ia] = sign * scale * (point[j1] * w[j2] - point[j2] * w[j1])
            col[ia + j] = scale
        jac_t[ia:ie, n + 6] = cfg.size_prior * self.root_n
        if self.table_z is not None:
            ds_dv, ds_da, ds_de = _support_grad(rot[2], a, e)
            v = rot[2]  # dS/dtheta_m = ds_dv . v x w_m = w_m . ds_dv x v (0 for the yaw, w = v)
            ds_drot = w.T @ np.array([ds_dv[1] * v[2] - ds_dv[2] * v[1], ds_dv[2] * v[0] - ds_dv[0] * v[2],
                                      ds_dv[0] * v[1] - ds_dv[1] * v[0]])
            scale = cfg.table_weight * self.root_n
            rows = [(n + 7, -1.0)]  # gap = c_z - S - table_z
            if self.resting:
                rows.append((n + 8, 1.0))  # top = c_z + S - top_z
            elif res[n + 7] >= 0.0:
                rows = []  # above the table: min(gap, 0) is flat
            for row, sign in rows:
                col = jac_t[:, row]
                col[2] = scale
                col[3:ia] = sign * scale * ds_drot
                col[ia:ie] = sign * scale * ds_da
                col[ie:] = sign * scale * ds_de
        return jac_t.T


def _fit_from(points_h: np.ndarray, span: float, init: tuple[np.ndarray, np.ndarray, np.ndarray],
              table_z: float | None, resting: bool, cfg: FitSettings, top_z: float,
              jac: str = "analytic") -> tuple[_FitProblem, np.ndarray, float]:
    """One least-squares run from ``init`` on the points in homogeneous coordinates (4, n) whose largest extent is
    ``span``: the problem, its solution and cost. A resting object only turns about the vertical (it lies on a
    face); otherwise the rotation is free. ``jac="2-point"`` (or another SciPy ``jac`` string) fits with SciPy's
    finite-difference Jacobian instead of the analytic one, as a reference."""
    center0, rot0, axes0 = init
    problem = _FitProblem(points_h, rot0, table_z, resting, top_z, cfg)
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
    best: tuple[_FitProblem, np.ndarray, float] | None = None
    for init in inits:
        fit = _fit_from(points_h, span, init, table_z, resting, cfg, top_z, jac)
        if best is None or fit[2] < best[2]:
            best = fit
    assert best is not None
    c, rot, _, a, e = best[0].unpack(best[1])
    rms = float(np.sqrt(np.mean(_radial_distance((pts - c) @ rot, a, e) ** 2)))
    return Superquadric(c.copy(), rot, a.copy(), e.copy(), rms)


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
