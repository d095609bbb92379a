"""Head RGB-D camera: RGB, depth [m] and object segmentation from MuJoCo's offscreen renderer, and the pinhole model.

MuJoCo cameras look along their local -z with +y up (OpenGL convention); a pixel (row r, column c) with depth z
back-projects to the camera-frame point ((c - cx) z / f, -(r - cy) z / f, -z).
"""

from __future__ import annotations

import math
import os

import mujoco
import numpy as np

from envs import constants as C


def intrinsics(width: int = C.CAMERA_WIDTH, height: int = C.CAMERA_HEIGHT,
               fovy_deg: float = C.CAMERA_FOVY_DEG) -> tuple[float, float, float]:
    """(f, cx, cy) in pixels for a square-pixel MuJoCo camera (f = (H/2) / tan(fovy/2))."""
    f = (height / 2.0) / math.tan(math.radians(fovy_deg) / 2.0)
    return f, width / 2.0, height / 2.0


def _headless() -> bool:
    return not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def ensure_offscreen_gl() -> None:
    """Render through EGL on a headless machine even when ``mujoco`` was imported before ``MUJOCO_GL`` was set.

    MuJoCo picks its OpenGL backend once, when ``mujoco`` is first imported: imported before ``envs`` set
    ``MUJOCO_GL=egl`` (e.g. ``import mujoco`` first in a script), it picked GLFW, which cannot open a window
    without a display, and ``mujoco.Renderer`` then fails with "an OpenGL platform library has not been loaded".
    In that case (no display, ``MUJOCO_GL`` unset or ``egl``) the renderer's context class is switched to EGL. An
    explicit other choice (``MUJOCO_GL=osmesa``/``glfw``/``glx``) is left alone.
    """
    from mujoco.rendering.classic import gl_context

    cls = getattr(gl_context, "GLContext", None)
    if cls is None or getattr(cls, "__module__", "") != "mujoco.glfw" or not _headless():
        return
    if os.environ.get("MUJOCO_GL", "").strip().lower() not in ("", "egl"):
        return
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    from mujoco.egl import GLContext

    gl_context.GLContext = GLContext


class HeadCamera:
    """Renders one named camera; the renderer is created on first use so state-only envs never touch OpenGL."""

    def __init__(self, model: mujoco.MjModel, camera: str = C.CAMERA_NAME, width: int = C.CAMERA_WIDTH,
                 height: int = C.CAMERA_HEIGHT) -> None:
        self.model, self.camera, self.width, self.height = model, camera, width, height
        self._renderer: mujoco.Renderer | None = None

    @property
    def renderer(self) -> mujoco.Renderer:
        if self._renderer is None:
            ensure_offscreen_gl()
            self._renderer = mujoco.Renderer(self.model, height=self.height, width=self.width)
        return self._renderer

    def rgb(self, data: mujoco.MjData, camera: str | None = None) -> np.ndarray:
        r = self.renderer
        r.update_scene(data, camera=camera or self.camera)
        return r.render().copy()

    def depth(self, data: mujoco.MjData) -> np.ndarray:
        r = self.renderer
        r.enable_depth_rendering()
        try:
            r.update_scene(data, camera=self.camera)
            return r.render().copy()
        finally:
            r.disable_depth_rendering()

    def segmentation(self, data: mujoco.MjData) -> np.ndarray:
        """(H, W) geom ids (-1 for background)."""
        r = self.renderer
        r.enable_segmentation_rendering()
        try:
            r.update_scene(data, camera=self.camera)
            seg = r.render()
        finally:
            r.disable_segmentation_rendering()
        ids = seg[..., 0].astype(np.int64)
        ids[seg[..., 1] != int(mujoco.mjtObj.mjOBJ_GEOM)] = -1
        return ids

    def pose(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        cam = data.camera(self.camera)
        return cam.xpos.copy(), cam.xmat.reshape(3, 3).copy()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def depth_to_points(depth: np.ndarray, mask: np.ndarray, cam_pos: np.ndarray, cam_rot: np.ndarray,
                    fovy_deg: float = C.CAMERA_FOVY_DEG) -> np.ndarray:
    """World-frame points (N, 3) of the masked pixels of a MuJoCo depth image."""
    h, w = depth.shape
    f, cx, cy = intrinsics(w, h, fovy_deg)
    rows, cols = np.nonzero(mask)
    z = depth[rows, cols]
    pts_cam = np.column_stack([(cols + 0.5 - cx) * z / f, -(rows + 0.5 - cy) * z / f, -z])
    return pts_cam @ cam_rot.T + cam_pos
