"""The ``assets/`` folder as data: the real YCB objects the code loads by name, and small OBJ read/write helpers.

Each ``assets/objects/<name>/`` holds ``object.json`` (mass [kg], outer extents [m], colour, provenance),
``visual.obj`` (the scan's triangles in the resting frame: z up, origin at the bounding-box centre) and
``collision_<i>.obj`` (its CoACD convex pieces). ``python -m envs.export_assets --ycb-source DIR`` makes them from
the YCB files; the env then loads them without trimesh or CoACD.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np

from envs.errors import ModelBuildError
from envs.objects import ObjectSpec

ASSETS_DIR = Path(__file__).resolve().parents[1] / "assets"
OBJECTS_DIR = ASSETS_DIR / "objects"
OBJECT_JSON = "object.json"


@functools.lru_cache(maxsize=1)
def shipped_objects() -> tuple[str, ...]:
    """Names of the objects under ``assets/objects`` (empty when the folder is absent, e.g. a wheel install)."""
    if not OBJECTS_DIR.is_dir():
        return ()
    return tuple(sorted(p.parent.name for p in OBJECTS_DIR.glob(f"*/{OBJECT_JSON}")))


@functools.lru_cache(maxsize=8)
def load_shipped_object(name: str) -> ObjectSpec:
    """The ``ObjectSpec`` of ``assets/objects/<name>`` (cached: its arrays are read-only)."""
    folder = OBJECTS_DIR / name
    try:
        meta = json.loads((folder / OBJECT_JSON).read_text())
    except (OSError, ValueError) as exc:
        raise ModelBuildError(f"cannot read {folder / OBJECT_JSON}: {exc}") from exc
    hulls = tuple(_frozen(read_obj(folder / f)[0]) for f in meta["collision"])
    verts, faces = read_obj(folder / meta["visual"])
    return ObjectSpec(name=name, mass=float(meta["mass"]), extents=tuple(meta["extents"]), meshes=hulls,
                      rgba=tuple(meta["rgba"]), visual=(_frozen(verts), _frozen(faces)))


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray | None = None, header: str = "") -> None:
    """Vertices (and 0-based triangles) as a minimal OBJ (``v``/``f`` lines, 1 um resolution)."""
    lines = [f"# {line}" for line in header.splitlines()]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in np.asarray(vertices, dtype=np.float64)]
    if faces is not None:
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in np.asarray(faces, dtype=np.int64)]
    path.write_text("\n".join(lines) + "\n")


def read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (n, 3) float64, triangles (m, 3) int64, 0-based) of an OBJ written by ``write_obj``."""
    verts, faces = [], []
    for line in Path(path).read_text().splitlines():
        if line.startswith("v "):
            verts.append(line[2:].split())
        elif line.startswith("f "):
            faces.append([int(t.split("/")[0]) - 1 for t in line[2:].split()])
    return np.array(verts, dtype=np.float64).reshape(-1, 3), np.array(faces, dtype=np.int64).reshape(-1, 3)
