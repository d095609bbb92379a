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

    def depth_and_segmentation(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """``(depth(data), segmentation(data))`` from one render pass instead of two.

        ``mujoco.Renderer`` renders its depth image with the segmentation flags set, so the depth and the
        segmentation colours of one such pass are both read back (``mjr_readPixels`` reads the two buffers at
        once) and converted as the renderer converts them: the arrays equal those of the two separate calls.
        Falls back to the two calls where the renderer's internals differ from what this relies on.
        """
        parts = self._depth_and_segids(data)
        if parts is None:
            return self.depth(data), self.segmentation(data)
        depth, segimage, segid_geom = parts
        return depth, segid_geom[segimage]

    def depth_and_geom_mask(self, data: mujoco.MjData, geoms: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Depth [m] (H, W) and the mask (H, W) of the pixels whose geom id ``g`` has ``geoms[g]`` True, from one
        render pass (as ``depth_and_segmentation``; the mask is ``geoms[ids] & (ids >= 0)`` of its ids)."""
        geoms = np.asarray(geoms, dtype=bool)
        parts = self._depth_and_segids(data)
        if parts is None:
            depth, ids = self.depth(data), self.segmentation(data)
            return depth, geoms[np.clip(ids, 0, None)] & (ids >= 0)
        depth, segimage, segid_geom = parts
        segid_mask = np.zeros(len(segid_geom), dtype=bool)
        shown = segid_geom >= 0
        segid_mask[shown] = geoms[segid_geom[shown]]
        return depth, segid_mask[segimage]

    def _depth_and_segids(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """One segmentation-flagged pass: depth [m] (H, W), the segmentation id image (H, W; 0 = background, else
        the scene geom's ``segid + 1``) and the geom id of each such id (-1: background or not a geom); None if
        this ``mujoco.Renderer`` lacks the internals it uses (then the caller renders the two passes)."""
        r = self.renderer
        scene, ctx, rect = (getattr(r, name, None) for name in ("_scene", "_mjr_context", "_rect"))
        if scene is None or ctx is None or rect is None or not hasattr(r, "_gl_context"):
            return None
        r.update_scene(data, camera=self.camera)
        segid_geom = np.full(scene.ngeom + 1, -1, dtype=np.int64)
        for g in scene.geoms[:scene.ngeom]:
            if g.segid != -1 and g.objtype == int(mujoco.mjtObj.mjOBJ_GEOM):
                segid_geom[g.segid + 1] = g.objid
        self._skip_meshes_outside_view(scene)
        flags = scene.flags.copy()
        try:
            # The flags mujoco.Renderer.render sets for both its depth and its segmentation images.
            scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
            scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
            if r._gl_context:
                r._gl_context.make_current()
            rgb = np.empty((self.height, self.width, 3), dtype=np.uint8)
            raw = np.empty((self.height, self.width), dtype=np.float32)
            mujoco.mjr_render(rect, scene, ctx)
            mujoco.mjr_readPixels(rgb, raw, rect, ctx)
        finally:
            np.copyto(scene.flags, flags)
        high_bytes = _any_green_blue(rgb)
        if r._gl_context:  # EGL, OSMesa and GLFW images come out upside down (as in mujoco.Renderer.render)
            rgb, raw = rgb[::-1], raw[::-1]
        depth = _metric_depth(raw, self.model, orthographic=bool(scene.camera[0].orthographic))
        if high_bytes:
            image3 = rgb.astype(np.uint32)
            segimage = image3[:, :, 0] + image3[:, :, 1] * (2**8) + image3[:, :, 2] * (2**16)
        else:  # no green or blue bytes (fewer than 255 scene geoms): the id is the red byte
            segimage = rgb[..., 0]
        return depth, segimage, segid_geom

    def _skip_meshes_outside_view(self, scene: mujoco.MjvScene) -> None:
        """Leave out of the scene's next render the mesh geoms whose bounding box lies wholly outside the view
        frustum (beyond one of its side planes or behind the near plane, with a 1 cm margin): they cannot put a
        sample in the image, and in the segmentation render (no lighting, so no shadows or reflections) nothing
        else of them shows. The arm's meshes (~100k triangles) are mostly outside the head camera's view, and
        llvmpipe (software GL) transforms and clips each of their triangles: skipping them saves ~20% of a pass.
        A mesh geom is skipped by giving its scene copy ``dataid = -1`` (mjr_render then draws no mesh for it);
        ``update_scene`` rebuilds the scene before every render."""
        mesh, geom = int(mujoco.mjtGeom.mjGEOM_MESH), int(mujoco.mjtObj.mjOBJ_GEOM)
        idx = [i for i in range(scene.ngeom) if scene.geoms[i].type == mesh and scene.geoms[i].objtype == geom
               and scene.geoms[i].dataid >= 0]
        if not idx:
            return
        c0, c1 = scene.camera[0], scene.camera[1]  # mjr_render draws a mono view from their average
        if c0.orthographic or c0.frustum_near <= 0.0:
            return
        pos = (np.asarray(c0.pos, np.float64) + np.asarray(c1.pos, np.float64)) / 2.0
        fwd = np.asarray(c0.forward, np.float64) + np.asarray(c1.forward, np.float64)
        up = np.asarray(c0.up, np.float64) + np.asarray(c1.up, np.float64)
        fwd /= np.linalg.norm(fwd)
        up -= (up @ fwd) * fwd
        up /= np.linalg.norm(up)
        right = np.cross(fwd, up)
        near = float(c0.frustum_near)
        half_w = float(c0.frustum_width) or 0.5 * self.width / self.height * (c0.frustum_top - c0.frustum_bottom)
        left, right_edge = (c0.frustum_center - half_w) / near, (c0.frustum_center + half_w) / near
        bottom, top = c0.frustum_bottom / near, c0.frustum_top / near
        geoms = [scene.geoms[i] for i in idx]
        aabb = self.model.geom_aabb[[g.objid for g in geoms]]  # (n, 6): centre, half-sizes in the geom frame
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], np.float64)
        local = aabb[:, None, :3] + signs[None] * aabb[:, None, 3:]  # (n, 8, 3) box corners
        mats = np.array([np.asarray(g.mat, np.float64).reshape(3, 3) for g in geoms])
        centers = np.array([np.asarray(g.pos, np.float64) for g in geoms])
        world = np.einsum("nij,nkj->nki", mats, local) + centers[:, None]
        v = world - pos
        x, y, z = v @ right, v @ up, v @ fwd  # (n, 8) camera coordinates (z along the view)
        margin = 0.01
        outside = ((z < near - margin).all(axis=1)
                   | ((x - right_edge * z) / math.hypot(1.0, right_edge) > margin).all(axis=1)
                   | ((left * z - x) / math.hypot(1.0, left) > margin).all(axis=1)
                   | ((y - top * z) / math.hypot(1.0, top) > margin).all(axis=1)
                   | ((bottom * z - y) / math.hypot(1.0, bottom) > margin).all(axis=1))
        for g, out in zip(geoms, outside, strict=True):
            if out:
                g.dataid = -1

    def pose(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        cam = data.camera(self.camera)
        return cam.xpos.copy(), cam.xmat.reshape(3, 3).copy()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


_GREEN_BLUE = np.tile(np.array([0, 255, 255], dtype=np.uint8), 4).view(np.uint32)
"""Masks of the green and blue bytes of 4 RGB pixels (12 bytes) read as 3 uint32 words (any byte order)."""


def _any_green_blue(rgb: np.ndarray) -> bool:
    """``rgb[..., 1:].any()`` of a C-contiguous (H, W, 3) uint8 image, ~6x faster (word-wise on 4 pixels)."""
    if rgb.size % 12 or not rgb.flags.c_contiguous:
        return bool(rgb[..., 1:].any())
    words = rgb.reshape(-1).view(np.uint32).reshape(-1, 3)
    return bool(np.bitwise_and(words, _GREEN_BLUE).any())


def _metric_depth(raw: np.ndarray, model: mujoco.MjModel, *, orthographic: bool) -> np.ndarray:
    """Metric depth [m] of a raw (reversed-Z) depth buffer, computed exactly as ``mujoco.Renderer.render`` does."""
    extent = model.stat.extent
    zfar = np.float32(model.vis.map.zfar * extent)
    znear = np.float32(model.vis.map.znear * extent)
    out_64 = raw.astype(np.float64)  # C-contiguous, whatever the layout of raw
    if orthographic:
        out_64 = zfar - out_64 * (zfar - znear)
    else:
        c_coef = -(zfar + znear) / (zfar - znear)
        d_coef = -(np.float32(2) * zfar * znear) / (zfar - znear)
        c_coef = np.float32(-0.5) * c_coef - np.float32(0.5)
        d_coef = np.float32(-0.5) * d_coef
        out_64 += c_coef  # in place: the same float64 arithmetic as d_coef / (out_64 + c_coef)
        np.divide(d_coef, out_64, out=out_64)
    return out_64.astype(np.float32)


def depth_to_points(depth: np.ndarray, mask: np.ndarray, cam_pos: np.ndarray, cam_rot: np.ndarray,
                    fovy_deg: float = C.CAMERA_FOVY_DEG) -> np.ndarray:
    """World-frame points (N, 3) of the masked pixels of a MuJoCo depth image."""
    rows, cols = np.nonzero(mask)
    return pixels_to_points(rows, cols, depth[rows, cols], depth.shape, cam_pos, cam_rot, fovy_deg)


def pixels_to_points(rows: np.ndarray, cols: np.ndarray, z: np.ndarray, shape: tuple[int, int],
                     cam_pos: np.ndarray, cam_rot: np.ndarray, fovy_deg: float = C.CAMERA_FOVY_DEG) -> np.ndarray:
    """World-frame points (N, 3) of the pixels (rows, cols) with depths z of a MuJoCo depth image of ``shape``."""
    h, w = shape
    f, cx, cy = intrinsics(w, h, fovy_deg)
    pts_cam = np.column_stack([(cols + 0.5 - cx) * z / f, -(rows + 0.5 - cy) * z / f, -z])
    return pts_cam @ cam_rot.T + cam_pos
