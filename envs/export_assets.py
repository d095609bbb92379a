"""``python -m envs.export_assets``: write ``assets/`` from the code (Menagerie layout), or check it is up to date.

- ``icub/icub_right.xml``: the robot, once (the icub-models upper body, our hand, tendons, the 22 position servos,
  the head camera's mount), with the ``<default>`` classes of ``envs/robot/classes.py``.
- ``scene_<object>.xml`` for every named object: options, the table, the object, the scene's cameras and lights, and
  ``<include file="icub/icub_right.xml"/>``; it compiles to exactly the world ``ICubGraspEnv`` builds
  (``build_scene_spec``): every field of the two ``MjModel`` objects is equal (``envs.robot.mjcf.model_differences``,
  checked on every export).
  Open it with ``python -m mujoco.viewer --mjcf=assets/scene_<object>.xml``; all paths are relative to ``assets/``.
- ``head_cam/<object>.xml``: the head camera, which turns towards the scene's object. MJCF cannot pass a name from a
  scene into an included file, so the robot file attaches the camera (``<attach model="head_cam" .../>`` in its
  mount) and each scene names the file that says what it looks at (``envs/robot/mjcf.py`` says why).
- ``icub/meshes/*.stl``: the iCub meshes the robot uses, copied from the ``icub-models`` package (CC BY-SA 4.0; see
  ``icub/README.md``).
- ``objects/<name>/``: the real YCB objects (``--ycb-source DIR`` re-imports them from the YCB files: conventions,
  resting frame, CoACD pieces; ``object.json`` holds mass and extents) and the OBJ files the scenes reference.

A file that exists with other content is refused (exit 2) unless ``--force``; ``--check`` writes nothing and exits 1
when a file differs (what ``tests/envs/test_assets.py`` checks).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import tempfile
from pathlib import Path

import mujoco
import numpy as np

from envs.assets import ASSETS_DIR, OBJECT_JSON, write_obj
from envs.errors import GpaynError, ModelBuildError, cli_main
from envs.robot.mjcf import (
    HEAD_CAM_COMMENT,
    HEAD_CAM_DIR,
    ROBOT_COMMENT,
    ROBOT_FILE,
    SCENE_COMMENT,
    compile_files,
    exact_mjcf,
    model_differences,
    serialize,
    split_robot,
)

log = logging.getLogger(__name__)

YCB_SOURCES = {  # name -> (file in the YCB folder, mass [kg] of the reference object files)
    "004_sugar_box_mesh": ("004_sugar_box_textured.obj", 0.514),
    "006_mustard_bottle_mesh": ("006_mustard_bottle_textured.obj", 0.603),
    "010_potted_meat_can_mesh": ("010_potted_meat_can_textured.gltf", 0.370),
}
ICUB_MESH_DIR = "icub/meshes"


def ycb_object_files(source: Path) -> dict[str, bytes]:
    """``objects/<name>/...`` files of the three YCB objects imported from ``source`` (paths relative to assets)."""
    from envs.mesh_import import import_mesh
    from envs.objects import PROXIES

    files: dict[str, bytes] = {}
    licence = source / "LICENSE.txt"
    for name, (file, mass) in YCB_SOURCES.items():
        obj = import_mesh(source / file, name=name, mass=mass)
        folder = f"objects/{name}"
        verts, faces = obj.visual  # type: ignore[misc]
        files[f"{folder}/visual.obj"] = _obj_bytes(np.round(verts, 6), faces, f"{name}: {file} (YCB, CC BY 4.0)")
        for i, hull in enumerate(obj.meshes):
            files[f"{folder}/collision_{i}.obj"] = _obj_bytes(np.round(hull, 6), None, f"{name}: CoACD piece {i}")
        meta = {"name": name, "mass": mass, "extents": [round(e, 6) for e in obj.extents],
                "rgba": list(PROXIES[name.removesuffix("_mesh")].rgba), "visual": "visual.obj",
                "collision": [f"collision_{i}.obj" for i in range(len(obj.meshes))],
                "source": {"file": file, "licence": "CC BY 4.0", "origin": "YCB object set via RobotLocomotion/models",
                           "import": "envs.mesh_import.import_mesh (max_hulls 16, threshold 0.08, CoACD seed 0)"}}
        files[f"{folder}/{OBJECT_JSON}"] = (json.dumps(meta, indent=2) + "\n").encode()
        if licence.is_file():
            files[f"{folder}/LICENSE.txt"] = licence.read_bytes()
    return files


def _obj_bytes(verts: np.ndarray, faces: np.ndarray | None, header: str) -> bytes:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "m.obj"
        write_obj(path, verts, faces, header)
        return path.read_bytes()


def scene_files(name: str) -> dict[str, bytes]:
    """``scene_<name>.xml``, ``head_cam/<name>.xml``, the robot file and every mesh file they reference (paths
    relative to assets). Raises ``ModelBuildError`` if these files would not compile to the model the code builds."""
    from envs.objects import get_object
    from envs.scene import build_scene, build_scene_spec

    obj = get_object(name)
    spec = build_scene_spec(obj)
    files = mesh_files(spec, name)
    robot, scene, head_cam = split_robot(exact_mjcf(spec, files), name)
    files[ROBOT_FILE] = serialize(robot, ROBOT_COMMENT)
    files[f"{HEAD_CAM_DIR}/{name}.xml"] = serialize(head_cam, HEAD_CAM_COMMENT.format(name=name))
    files[f"scene_{name}.xml"] = serialize(scene, SCENE_COMMENT.format(name=name))
    differ = model_differences(compile_files(files, f"scene_{name}.xml"), build_scene(obj))
    if differ:
        raise ModelBuildError(f"scene_{name}.xml would not compile to the model the code builds ({', '.join(differ)} "
                              "differ); nothing was written")
    return files


def mesh_files(spec: mujoco.MjSpec, name: str) -> dict[str, bytes]:
    """The mesh files of ``spec`` (paths relative to assets); ``spec``'s meshes then refer to these files."""
    files: dict[str, bytes] = {}
    for mesh in spec.meshes:
        if mesh.file:  # an iCub mesh of the icub-models package
            rel = f"{ICUB_MESH_DIR}/{Path(mesh.file).name}"
            files[rel] = Path(mesh.file).read_bytes()
        else:  # an object mesh given by its vertices (and triangles)
            rel = f"objects/{name}/" + ("visual.obj" if mesh.name.endswith("_visual")
                                        else f"collision_{mesh.name.rsplit('_', 1)[-1]}.obj")
            verts = np.asarray(mesh.uservert, dtype=np.float64).reshape(-1, 3)
            faces = np.asarray(mesh.userface, dtype=np.int64).reshape(-1, 3) if len(mesh.userface) else None
            header = (f"{name}: {YCB_SOURCES[name][0]} (YCB, CC BY 4.0)" if faces is not None and name in YCB_SOURCES
                      else f"{name}: CoACD piece {rel.rsplit('_', 1)[-1][:-4]}")
            files[rel] = _obj_bytes(verts, faces, header)
            mesh.uservert, mesh.userface = [], []
        mesh.file = rel
    return files


def icub_licence() -> bytes:
    """The licence text of the installed ``icub-models`` (CC BY-SA 4.0), shipped next to its meshes."""
    from importlib.metadata import distribution

    dist = distribution("icub-models")
    for f in dist.files or []:
        if f.name in ("LICENSE", "LICENSE.txt", "LICENSE.md"):
            return Path(dist.locate_file(f)).read_bytes()
    raise GpaynError("the installed icub-models has no LICENSE file; cannot ship its meshes")


def plan(ycb_source: Path | None) -> dict[str, bytes]:
    """Every file of ``assets/`` the code makes (the YCB object files only when ``ycb_source`` is given)."""
    from envs.objects import object_names

    files = ycb_object_files(ycb_source) if ycb_source is not None else {}
    files["icub/LICENSE"] = icub_licence()
    for name in object_names():
        scene = scene_files(name)
        if ROBOT_FILE in files and scene[ROBOT_FILE] != files[ROBOT_FILE]:
            raise ModelBuildError(f"the robot of scene_{name}.xml differs from the other scenes'; {ROBOT_FILE} must "
                                  "hold one robot for every scene")
        files.update(scene)
    return files


def differing(files: dict[str, bytes], out: Path) -> list[str]:
    return [rel for rel, data in sorted(files.items()) if not (out / rel).is_file() or (out / rel).read_bytes() != data]


def write(files: dict[str, bytes], out: Path, force: bool) -> list[str]:
    """Write what is missing or differs; without ``force`` refuse (before writing anything) if a file would change."""
    changed = differing(files, out)
    existing = [rel for rel in changed if (out / rel).exists()]
    if existing and not force:
        raise GpaynError(f"{len(existing)} files under {out} differ from the code (e.g. {existing[0]}); pass --force "
                         "to overwrite them (nothing was written)")
    for rel in changed:
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        (out / rel).write_bytes(files[rel])
    return changed


@cli_main()
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m envs.export_assets", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ASSETS_DIR, help=f"assets folder (default {ASSETS_DIR})")
    ap.add_argument("--ycb-source", type=Path, default=None,
                    help="folder with the YCB files (004_sugar_box_textured.obj, ...): re-import the real objects")
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 if a file differs from the code")
    ap.add_argument("--force", action="store_true", help="overwrite files that differ")
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if a.ycb_source is not None:
        missing = [f for f, _ in YCB_SOURCES.values() if not (a.ycb_source / f).is_file()]
        if missing:
            raise FileNotFoundError(f"{a.ycb_source} lacks {', '.join(missing)}")
        if a.out.resolve() == ASSETS_DIR.resolve() and not a.check:
            # The scenes of the real objects are built from what is under assets/objects: write those first.
            write(ycb_object_files(a.ycb_source), a.out, a.force)
            a.ycb_source = None
    files = plan(a.ycb_source)
    if a.check:
        bad = differing(files, a.out)
        for rel in bad:
            sys.stdout.write(f"differs: {a.out / rel}\n")
        sys.stdout.write(f"{len(files) - len(bad)}/{len(files)} files up to date in {a.out}\n")
        return 1 if bad else 0
    changed = write(files, a.out, a.force)
    size = sum(len(d) for d in files.values())
    sys.stdout.write(f"{a.out}: {len(changed)} files written, {len(files) - len(changed)} unchanged "
                     f"({len(files)} files, {size / 2**20:.1f} MiB); open one with "
                     f"python -m mujoco.viewer --mjcf={a.out / 'scene_004_sugar_box.xml'}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
