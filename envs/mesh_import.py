"""Real object meshes -> ``ObjectSpec``: file conventions, resting frame, CoACD collision pieces, a decomposition cache.

Conventions (the file formats', not guessed from the shape):

- glTF/GLB are +Y up (glTF 2.0 spec, "Coordinate System and Units"), metres: rotated so +Y becomes +Z.
- OBJ, STL, PLY and OFF carry no up axis; they are read as +Z up, metres (the YCB / ROS convention of the YCB-Video
  ``models/`` files). ``up_axis`` overrides either.

The mesh is then turned onto its oriented bounding box (the box axis nearest the file's up stays up) and re-centred,
so the object stands on the table as the file has it stand. CoACD runs once per (file bytes,
parameters); its pieces are cached under ``$GPAYN_CACHE`` (default ``~/.cache/gpayn``)``/meshes``.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

import numpy as np

from envs.errors import ModelBuildError
from envs.objects import ObjectSpec

MESH_SUFFIXES = (".obj", ".glb", ".gltf", ".stl", ".ply", ".off")
Y_UP_SUFFIXES = (".glb", ".gltf")
_Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
"""(x, y, z) of a +Y-up file -> (x, -z, y): +Y becomes +Z, right-handed."""


def is_mesh_path(ref: str | Path) -> bool:
    """Whether an ``--object`` value names a mesh file rather than a registered object."""
    return Path(ref).suffix.lower() in MESH_SUFFIXES or os.sep in str(ref)


def mesh_object_name(path: str | Path) -> str:
    """The object (and MuJoCo body) name of a mesh file: its stem without ``_textured``, plus ``_mesh``."""
    stem = re.sub(r"[^A-Za-z0-9_.-]", "_", Path(path).stem.replace("_textured", ""))
    return stem if stem.endswith("_mesh") else f"{stem}_mesh"


def load_resting_mesh(path: str | Path, up_axis: str | None = None):  # noqa: ANN201 - trimesh.Trimesh
    """The file's triangles in the resting frame: z up, origin at the bounding-box centre, footprint axis-aligned.

    ``up_axis``: ``"+y"``/``"+z"`` (or ``"-y"``, ``"x"``, ...) overrides the format's convention.
    """
    import trimesh

    path = Path(path)
    if not path.is_file():
        raise ModelBuildError(f"mesh file not found: {path}")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise ModelBuildError(f"{path}: unsupported mesh format {path.suffix!r}; use one of {', '.join(MESH_SUFFIXES)}")
    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as exc:  # noqa: BLE001 - trimesh raises many types for bad files
        raise ModelBuildError(f"cannot read mesh {path}: {exc}") from exc
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ModelBuildError(f"no triangles in {path}")
    up = up_axis or ("+y" if path.suffix.lower() in Y_UP_SUFFIXES else "+z")
    verts = np.asarray(mesh.vertices, dtype=np.float64) @ _to_z_up(up).T
    verts = verts @ _obb_resting_rotation(verts).T
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    verts -= (lo + hi) / 2.0
    out = trimesh.Trimesh(verts, np.asarray(mesh.faces), process=False)
    if out.is_watertight and out.volume < 0:
        out.invert()
    return out


def _to_z_up(up: str) -> np.ndarray:
    """Rotation taking the file's ``up`` axis to +z."""
    m = re.fullmatch(r"([+-]?)([xyz])", up.strip().lower())
    if m is None:
        raise ModelBuildError(f"bad up axis {up!r}; use +x, -x, +y, -y, +z or -z")
    axis = np.zeros(3)
    axis["xyz".index(m.group(2))] = -1.0 if m.group(1) == "-" else 1.0
    if axis[2] == 1.0:
        return np.eye(3)
    if axis[1] == 1.0:
        return _Y_UP_TO_Z_UP
    # Rotation by 180 deg or 90 deg taking ``axis`` to z (Rodrigues about axis x z).
    z = np.array([0.0, 0.0, 1.0])
    k = np.cross(axis, z)
    if np.linalg.norm(k) < 1e-9:  # -z: turn about x
        return np.diag([1.0, -1.0, -1.0])
    k /= np.linalg.norm(k)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + K + K @ K  # sin = 1, cos = 0


def _obb_resting_rotation(verts: np.ndarray) -> np.ndarray:
    """Rotation onto the oriented bounding box's axes, keeping the one nearest +z as up (pointing up) and the
    frame right-handed: levels a scan whose base is a few degrees off (the YCB files are) without mirroring it."""
    import trimesh

    axes = trimesh.Trimesh(verts, process=False).bounding_box_oriented.primitive.transform[:3, :3]  # columns
    up = int(np.argmax(np.abs(axes[2])))
    z = axes[:, up] * np.sign(axes[2, up])
    x = axes[:, [a for a in range(3) if a != up][0]]
    return np.stack([x, np.cross(z, x), z])  # rows: the new x, y, z in file coordinates


def decompose(mesh, max_hulls: int = 16, threshold: float = 0.08) -> list[np.ndarray]:  # noqa: ANN001
    """CoACD convex pieces (vertex arrays) of ``mesh``; ``threshold`` is CoACD's concavity tolerance."""
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)), threshold=threshold,
                            max_convex_hull=max_hulls, seed=0)
    return [np.asarray(v, dtype=np.float64) for v, _ in parts]


def cache_dir() -> Path:
    return Path(os.environ.get("GPAYN_CACHE", Path.home() / ".cache" / "gpayn")) / "meshes"


def _cached_decomposition(path: Path, mesh, up: str, max_hulls: int, threshold: float) -> list[np.ndarray]:  # noqa: ANN001
    key = hashlib.sha256(path.read_bytes() + f"|{up}|{max_hulls}|{threshold}|v1".encode()).hexdigest()[:24]
    file = cache_dir() / f"{key}.npz"
    if file.is_file():
        with np.load(file) as z:
            return [z[f"hull_{i}"] for i in range(len(z.files))]
    hulls = decompose(mesh, max_hulls, threshold)
    try:
        file.parent.mkdir(parents=True, exist_ok=True)
        tmp = file.with_suffix(f".{os.getpid()}.tmp.npz")
        np.savez(tmp, **{f"hull_{i}": h for i, h in enumerate(hulls)})
        os.replace(tmp, file)
    except OSError:  # a read-only home: decompose again next time
        pass
    return hulls


def import_mesh(path: str | Path, *, name: str | None = None, mass: float, max_hulls: int = 16,
                threshold: float = 0.08, up_axis: str | None = None, cache: bool = True) -> ObjectSpec:
    """A real mesh file (OBJ/GLB/GLTF/STL/PLY, metres) as an ``ObjectSpec``: CoACD convex pieces for contact, the
    file's triangles for the cameras. ``mass`` [kg] is spread over the pieces by volume."""
    if not (mass > 0 and np.isfinite(mass)):
        raise ModelBuildError(f"object mass must be a positive number of kg, got {mass}")
    path = Path(path)
    mesh = load_resting_mesh(path, up_axis)
    up = up_axis or ("+y" if path.suffix.lower() in Y_UP_SUFFIXES else "+z")
    hulls = (_cached_decomposition(path, mesh, up, max_hulls, threshold) if cache
             else decompose(mesh, max_hulls, threshold))
    return ObjectSpec(name=name or mesh_object_name(path), mass=float(mass),
                      extents=tuple(float(e) for e in mesh.extents), meshes=tuple(hulls),
                      visual=(np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)))
