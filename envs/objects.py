"""YCB objects: dimension-true built-in proxies (a registry), the real YCB meshes shipped under ``assets/objects``
and any mesh file (``resolve_object``).

A proxy is a few primitives whose outer dimensions and total mass equal the real object's (YCB dimensions; the
masses of the reference object files). Each object is described in its *resting frame*: origin at the centre of its
bounding box, standing on the table in the pose the paper uses (sugar box and drill as in the reference configs),
so ``rest_height`` is the origin's height above the table top.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import mujoco
import numpy as np

from envs import constants as C
from envs.errors import InvalidChoiceError, ModelBuildError

VISUAL_GROUP = 2
"""Geom group of an imported mesh's triangles (no contact, no mass): what the cameras and the viewer show."""
COLLISION_GROUP = 3
"""Geom group of an imported mesh's convex pieces: hidden by default in the cameras and the viewer (Menagerie)."""
VISUAL_CONAFFINITY = 1 << 3
"""The visual mesh's conaffinity: a bit no geom's contype has, so it never collides, yet it is not
``contype = conaffinity = 0``, which the compiler's ``discardvisual`` (on since the URDF import) would drop."""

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
    visual: tuple[np.ndarray, np.ndarray] | None = field(default=None, compare=False)
    """(vertices, triangles) the cameras see, for imported meshes; the convex pieces then only collide."""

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


def object_names() -> list[str]:
    """Every object usable by name: the proxies (and registered objects) and the real meshes under ``assets/``."""
    from envs.assets import shipped_objects

    return sorted({*PROXIES, *shipped_objects()})


def get_object(name: str) -> ObjectSpec:
    """An object by name: a proxy (or registered object), else a real mesh shipped under ``assets/objects``
    (raises ``InvalidChoiceError`` naming the valid objects)."""
    if name in PROXIES:
        return PROXIES[name]
    from envs.assets import load_shipped_object, shipped_objects

    if name in shipped_objects():
        return load_shipped_object(name)
    raise InvalidChoiceError("object (or a mesh file path)", name, object_names())


def resolve_object(ref: str, mass: float | None = None) -> ObjectSpec:
    """``ref`` as a named object or a mesh file (``import_mesh``; ``mass`` [kg] is then required). ``mass`` given
    with a named object replaces its mass."""
    from envs.mesh_import import import_mesh, is_mesh_path

    if mass is not None and not (mass > 0 and np.isfinite(mass)):
        raise ModelBuildError(f"object mass must be a positive number of kg, got {mass}")
    if ref not in PROXIES and is_mesh_path(ref):
        if mass is None:
            raise ModelBuildError(f"{ref} is a mesh file: give its mass (--object-mass KG / object_mass=KG)")
        return import_mesh(ref, mass=mass)
    obj = get_object(ref)
    return obj if mass is None else replace(obj, mass=float(mass))


def check_object(ref: str, mass: float | None = None) -> None:
    """Validate an object reference cheaply (no mesh decomposition): a known name, or an existing mesh file with a
    mass."""
    from envs.mesh_import import MESH_SUFFIXES, is_mesh_path

    if mass is not None and not (mass > 0 and np.isfinite(mass)):
        raise ModelBuildError(f"object mass must be a positive number of kg, got {mass}")
    if ref in PROXIES or not is_mesh_path(ref):
        if ref not in object_names():
            raise InvalidChoiceError("object (or a mesh file path)", ref, object_names())
        return
    path = Path(ref)
    if not path.is_file():
        raise ModelBuildError(f"mesh file not found: {path}")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise ModelBuildError(f"{path}: unsupported mesh format {path.suffix!r}; use one of {', '.join(MESH_SUFFIXES)}")
    if mass is None:
        raise ModelBuildError(f"{ref} is a mesh file: give its mass (--object-mass KG / object_mass=KG)")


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
            if obj.visual is not None:
                geom.group = COLLISION_GROUP
            _set_object_contact(geom)
    if obj.visual is not None:
        verts, faces = obj.visual
        spec.add_mesh(name=f"{obj.name}_visual", uservert=np.asarray(verts, dtype=np.float64).ravel().tolist(),
                      userface=np.asarray(faces, dtype=np.int64).ravel().tolist(),
                      inertia=mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL)
        body.add_geom(name=f"{obj.name}_visual", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"{obj.name}_visual",
                      contype=0, conaffinity=VISUAL_CONAFFINITY, density=0.0, group=VISUAL_GROUP, rgba=list(obj.rgba))
    return body


def _set_object_contact(geom: mujoco.MjsGeom) -> None:
    geom.friction = list(OBJECT_FRICTION)
    geom.solref = list(OBJECT_SOLREF)
    geom.condim = OBJECT_CONDIM
    geom.contype, geom.conaffinity = C.WORLD_CONTYPE, C.WORLD_CONAFFINITY


def _hull_volume(verts: np.ndarray) -> float:
    from scipy.spatial import ConvexHull

    return float(ConvexHull(verts).volume)


def import_mesh(path: str | Path, **kwargs: object) -> ObjectSpec:
    """``envs.mesh_import.import_mesh`` (kept here for existing callers)."""
    from envs.mesh_import import import_mesh as _import

    return _import(path, **kwargs)  # type: ignore[arg-type]
