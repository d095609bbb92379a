"""The superquadric as a shape: its implicit function, radial distance, support function and surface samples.

Kept apart from the fit (``superquadric_fit``, ``superquadric_residuals``) and the hand poses (``superquadric_grasps``)
because both need the same few formulas, evaluated in the superquadric's local frame on (N, 3) arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

EPS_BOUNDS = (0.1, 1.9)
"""Shape exponents: 0.1 is nearly a box, 1 an ellipsoid, 2 a diamond; beyond 2 the shape is not convex."""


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
        return local_inside_outside(self.local(points), self.axes, self.eps)

    def radial_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance along the ray from the centre (positive outside) [m]."""
        return local_radial_distance(self.local(points), self.axes, self.eps)

    def support(self, direction: np.ndarray) -> float:
        """max over the surface of ``direction . (x - center)``: how far the shape reaches along a world direction."""
        return local_support(self.rotation.T @ np.asarray(direction, dtype=np.float64), self.axes, self.eps)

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


def local_inside_outside(local: np.ndarray, axes: np.ndarray, eps: np.ndarray) -> np.ndarray:
    """The implicit function F of points (N, 3) in the superquadric's frame: < 1 inside, 1 on the surface."""
    e1, e2 = eps
    q = np.abs(local) / axes + 1e-12
    xy = q[:, 0] ** (2.0 / e2) + q[:, 1] ** (2.0 / e2)
    return xy ** (e2 / e1) + q[:, 2] ** (2.0 / e1)


def local_radial_distance(local: np.ndarray, axes: np.ndarray, eps: np.ndarray) -> np.ndarray:
    """Signed distance [m] of points (N, 3) in the superquadric's frame along the ray from its centre."""
    f = local_inside_outside(local, axes, eps)
    return np.linalg.norm(local, axis=1) * (1.0 - f ** (-eps[0] / 2.0))


def local_support(v: np.ndarray, axes: np.ndarray, eps: np.ndarray) -> float:
    """Support function along a direction ``v`` in the superquadric's frame: the superquadric is the unit ball of
    nested p-norms (p = 2/e), so its support function is the dual nested norm with q = 2 / (2 - e). (Scalar
    arithmetic: the fit calls it at every evaluation.)"""
    e1, e2 = float(eps[0]), float(eps[1])
    q1, q2 = 2.0 / (2.0 - e1), 2.0 / (2.0 - e2)
    w0, w1, w2 = (abs(float(t)) for t in np.asarray(v) * axes)
    s = max(w0, w1, w2, 1e-12)  # scale out to avoid overflow for large q
    w0, w1, w2 = w0 / s, w1 / s, w2 / s
    inner = (w0**q2 + w1**q2) ** (1.0 / q2)
    return s * (inner**q1 + w2**q1) ** (1.0 / q1)


def _xlogx(x: float) -> float:
    return x * math.log(x) if x > 0.0 else 0.0


def local_support_grad(v: np.ndarray, axes: np.ndarray, eps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gradients of ``local_support(v, axes, eps)`` with respect to ``v``, ``axes`` and ``eps``."""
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
