"""YCB objects: dimension-true built-in proxies (a registry) and an importer for real YCB meshes.

A proxy is a few primitives whose outer dimensions and total mass equal the real object's (YCB dimensions; the
masses of the reference object files). Each object is described in its *resting frame*: origin at the centre of its
bounding box, standing on the table in the pose the paper uses (sugar box and drill as in the reference configs),
so ``rest_height`` is the origin's height above the table top.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from envs import constants as C
from envs.errors import InvalidChoiceError, ModelBuildError

# Object contact parameters of the reference collision class (spec 1.8).
OBJECT_FRICTION = (0.5, 0.005, 0.0001)
OBJECT_SOLREF = (0.004, 1.0)
OBJECT_CONDIM = 6


@dataclass(frozen=True)
class Part:
    """One primitive of a proxy: MuJoCo geom type name, size, and pose in the object frame."""

    type: str  # "box" | "cylinder" | "capsule" | "ellipsoid"
    size: tuple[float, ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ObjectSpec:
    """A simulated object: its parts (or convex meshes), mass, colour, and outer extents in the resting frame."""

    name: str
    mass: float
    extents: tuple[float, float, float]
    """Outer size [m] along the resting frame's x, y, z."""
    parts: tuple[Part, ...] = ()
    meshes: tuple[np.ndarray, ...] = field(default=(), compare=False)
    """Convex pieces (vertex arrays, object frame) for imported meshes."""
    rgba: tuple[float, float, float, float] = (0.8, 0.3, 0.2, 1.0)

    @property
    def rest_height(self) -> float:
        """Height of the origin above the table top when resting [m]."""
        return self.extents[2] / 2.0


_Y90 = (0.7071068, 0.0, 0.7071068, 0.0)
_X90 = (0.7071068, 0.7071068, 0.0, 0.0)

# Dimensions: YCB object set (Calli et al.), checked against the real meshes in tests (within 10%).
PROXIES: dict[str, ObjectSpec] = {
    # Lying on its long side as in the reference config: 4.5 cm across, 17.6 cm long, 9.2 cm tall.
    "004_sugar_box": ObjectSpec("004_sugar_box", 0.514, (0.045, 0.176, 0.092),
                                (Part("box", (0.0225, 0.088, 0.046)),), rgba=(0.9, 0.85, 0.6, 1)),
    # Flattened bottle (elliptic body) with a shoulder and a cap, upright.
    "006_mustard_bottle": ObjectSpec("006_mustard_bottle", 0.603, (0.058, 0.095, 0.191), (
        Part("box", (0.029, 0.0475, 0.0675), (0.0, 0.0, -0.028)),
        Part("box", (0.024, 0.032, 0.015), (0.0, -0.005, 0.0545)),
        Part("cylinder", (0.012, 0.013), (0.0, -0.012, 0.0825)),
    ), rgba=(0.95, 0.8, 0.1, 1)),
    # Rounded rectangular can, upright.
    "010_potted_meat_can": ObjectSpec("010_potted_meat_can", 0.370, (0.057, 0.101, 0.084), (
        Part("box", (0.0285, 0.038, 0.042)),
        Part("cylinder", (0.0125, 0.042), (0.0, 0.038, 0.0)),
        Part("cylinder", (0.0125, 0.042), (0.0, -0.038, 0.0)),
    ), rgba=(0.2, 0.35, 0.8, 1)),
    # Bottle body with a narrower shoulder and a cap, upright.
    "021_bleach_cleanser": ObjectSpec("021_bleach_cleanser", 1.131, (0.067, 0.098, 0.250), (
        Part("box", (0.0335, 0.049, 0.0925), (0.0, 0.0, -0.0325)),
        Part("box", (0.025, 0.035, 0.02), (0.0, 0.01, 0.08)),
        Part("cylinder", (0.015, 0.0125), (0.0, 0.02, 0.1125)),
    ), rgba=(0.95, 0.95, 0.95, 1)),
    # Standing on handle + battery (reference pose): body barrel along x on top, handle down, battery at the base.
    "035_power_drill": ObjectSpec("035_power_drill", 0.895, (0.184, 0.057, 0.187), (
        Part("cylinder", (0.0285, 0.075), (0.017, 0.0, 0.065), _Y90),
        Part("cylinder", (0.006, 0.017), (-0.075, 0.0, 0.065), _Y90),
        Part("box", (0.02, 0.0225, 0.05), (0.03, 0.0, -0.005)),
        Part("box", (0.045, 0.0285, 0.02), (0.035, 0.0, -0.0735)),
    ), rgba=(0.1, 0.6, 0.6, 1)),
}


def get_object(name: str) -> ObjectSpec:
    """Look an object up in the registry (raises ``InvalidChoiceError`` naming the valid objects)."""
    if name not in PROXIES:
        raise InvalidChoiceError("object", name, PROXIES)
    return PROXIES[name]


def register_object(obj: ObjectSpec, *, overwrite: bool = False) -> None:
    """Add an object (e.g. an imported mesh) to the registry so environments can use it by name."""
    if obj.name in PROXIES and not overwrite:
        raise ModelBuildError(f"object {obj.name!r} is already registered (pass overwrite=True to replace it)")
    PROXIES[obj.name] = obj


def _part_volume(p: Part) -> float:
    s = p.size
    if p.type == "box":
        return 8 * s[0] * s[1] * s[2]
    if p.type == "cylinder":
        return np.pi * s[0] ** 2 * 2 * s[1]
    if p.type == "capsule":
        return np.pi * s[0] ** 2 * (2 * s[1] + 4 / 3 * s[0])
    return 4 / 3 * np.pi * s[0] * s[1] * s[2]


def add_object(spec: mujoco.MjSpec, obj: ObjectSpec, pos: tuple[float, float, float]) -> mujoco.MjsBody:
    """Add ``obj`` as a free body at ``pos``: geoms ``<name>_collision_<i>``, mass spread by volume."""
    body = spec.worldbody.add_body(name=obj.name, pos=list(pos))
    body.add_freejoint(name=f"{obj.name}_joint")
    if obj.parts:
        volumes = np.array([_part_volume(p) for p in obj.parts])
        for i, (part, vol) in enumerate(zip(obj.parts, volumes, strict=True)):
            gtype = getattr(mujoco.mjtGeom, f"mjGEOM_{part.type.upper()}")
            geom = body.add_geom(name=f"{obj.name}_collision_{i}", type=gtype,
                                 size=list(part.size) + [0.0] * (3 - len(part.size)), pos=list(part.pos),
                                 quat=list(part.quat), mass=obj.mass * vol / volumes.sum(), rgba=list(obj.rgba))
            _set_object_contact(geom)
    else:
        volumes = np.array([_hull_volume(v) for v in obj.meshes])
        for i, (verts, vol) in enumerate(zip(obj.meshes, volumes, strict=True)):
            mesh_name = f"{obj.name}_hull_{i}"
            spec.add_mesh(name=mesh_name, uservert=np.asarray(verts, dtype=np.float64).ravel().tolist())
            geom = body.add_geom(name=f"{obj.name}_collision_{i}", type=mujoco.mjtGeom.mjGEOM_MESH,
                                 meshname=mesh_name, mass=obj.mass * vol / volumes.sum(), rgba=list(obj.rgba))
            _set_object_contact(geom)
    return body


def _set_object_contact(geom: mujoco.MjsGeom) -> None:
    geom.friction = list(OBJECT_FRICTION)
    geom.solref = list(OBJECT_SOLREF)
    geom.condim = OBJECT_CONDIM
    geom.contype, geom.conaffinity = C.WORLD_CONTYPE, C.WORLD_CONAFFINITY


def _hull_volume(verts: np.ndarray) -> float:
    from scipy.spatial import ConvexHull

    return float(ConvexHull(verts).volume)


def import_mesh(path: str | Path, *, name: str | None = None, mass: float, max_hulls: int = 16,
                threshold: float = 0.08, up_axis: int = 2) -> ObjectSpec:
    """Turn a real mesh file (OBJ/GLB/GLTF, metres) into an ``ObjectSpec`` with CoACD convex collision pieces.

    The mesh is re-centred on its oriented bounding box and turned so the OBB's axis closest to ``up_axis`` of the
    file is the resting frame's z (YCB files are not axis-aligned). ``threshold`` is CoACD's concavity tolerance.
    """
    import trimesh

    path = Path(path)
    if not path.is_file():
        raise ModelBuildError(f"mesh file not found: {path}")
    mesh = trimesh.load(path, force="mesh")
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ModelBuildError(f"no triangles in {path}")
    to_obb = np.linalg.inv(mesh.bounding_box_oriented.primitive.transform)
    mesh.apply_transform(to_obb)
    # Make the OBB axis that was most aligned with the file's up axis the z axis.
    up_in_obb = to_obb[:3, :3][:, up_axis]
    order = np.argsort(-np.abs(up_in_obb))
    z_axis = order[0]
    perm = [a for a in (0, 1, 2) if a != z_axis] + [int(z_axis)]
    mesh.vertices = mesh.vertices[:, perm] * np.where(up_in_obb[z_axis] < 0, [1, -1, -1], [1, 1, 1])
    mesh.fix_normals()
    hulls = _decompose(mesh, max_hulls, threshold)
    return ObjectSpec(name=name or path.stem.replace("_textured", ""), mass=mass,
                      extents=tuple(float(e) for e in mesh.extents), meshes=tuple(hulls))


def _decompose(mesh, max_hulls: int, threshold: float) -> list[np.ndarray]:  # noqa: ANN001 - trimesh type
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(mesh.vertices, mesh.faces), threshold=threshold, max_convex_hull=max_hulls,
                            seed=0)
    return [np.asarray(v, dtype=np.float64) for v, _ in parts]
