"""The superquadric fit's least-squares problem: weighted residuals of a cloud and their analytic Jacobian.

Apart from the fit's procedure (``superquadric_fit``: downsampling, initial boxes, restarts) because this is the
part SciPy evaluates hundreds of times per fit: it works on preallocated (3, n) rows and reuses the residuals'
logarithms in the Jacobian, which ``tests/envs/test_superquadric.py`` checks against finite differences.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from envs.grasping.superquadric_shape import local_support, local_support_grad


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


class FitProblem:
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
        # The radial distance of local_radial_distance, through logarithms that the Jacobian reuses.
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
            sup = local_support(rot[2], a, e)  # the support along R^T z, the same along -R^T z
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
            ds_dv, ds_da, ds_de = local_support_grad(rot[2], a, e)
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
