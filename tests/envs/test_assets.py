"""``assets/`` is data the code regenerates: every committed scene compiles to exactly the model the env builds, the
robot lives once in ``icub/icub_right.xml``, the real YCB objects ship with their licence, and the importer honours
the mesh formats' conventions."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from envs.assets import ASSETS_DIR, OBJECTS_DIR, shipped_objects
from envs.objects import get_object, object_names
from envs.robot.mjcf import HEAD_CAM_DIR, ROBOT_FILE, load_xml, model_differences
from envs.scene import build_scene

REAL_OBJECTS = ("004_sugar_box_mesh", "006_mustard_bottle_mesh", "010_potted_meat_can_mesh")


def test_every_named_object_has_a_committed_scene() -> None:
    assert set(REAL_OBJECTS) <= set(shipped_objects())
    assert sorted(p.name for p in ASSETS_DIR.glob("scene_*.xml")) == [f"scene_{n}.xml" for n in object_names()]
    assert sorted(p.stem for p in (ASSETS_DIR / HEAD_CAM_DIR).glob("*.xml")) == object_names()


@pytest.mark.parametrize("name", object_names())
def test_committed_scene_compiles_to_exactly_the_code_built_model(name: str) -> None:
    """Every field of the two ``MjModel`` objects (all arrays, sizes, options, visual and statistic values; the
    file paths excepted) is equal, bit for bit."""
    loaded = load_xml(ASSETS_DIR / f"scene_{name}.xml")
    assert model_differences(loaded, build_scene(get_object(name))) == []


@pytest.mark.parametrize("name", ["004_sugar_box", "010_potted_meat_can_mesh"])
def test_committed_scene_saves_the_same_mjb_bytes_as_the_code_built_model(name: str, tmp_path) -> None:
    """With its meshes read from the same files, the code's model is byte for byte the committed scene's
    (``mj_saveModel``: names, paths, every array)."""
    from envs.export_assets import mesh_files
    from envs.scene import build_scene_spec

    spec = build_scene_spec(get_object(name))
    mesh_files(spec, name)  # the meshes now refer to assets/icub/meshes, assets/objects/<name>
    spec.meshdir = f"{ASSETS_DIR}/"
    mujoco.mj_saveModel(spec.compile(), str(tmp_path / "code.mjb"))
    mujoco.mj_saveModel(load_xml(ASSETS_DIR / f"scene_{name}.xml"), str(tmp_path / "files.mjb"))
    assert (tmp_path / "code.mjb").read_bytes() == (tmp_path / "files.mjb").read_bytes()


def test_every_scene_includes_the_one_robot_file() -> None:
    """A scene holds the world around the robot (its only joint is the object's free joint) and includes the robot."""
    import xml.etree.ElementTree as ET

    for name in object_names():
        scene = ET.parse(ASSETS_DIR / f"scene_{name}.xml").getroot()
        assert [e.get("file") for e in scene.iter("include")] == [ROBOT_FILE]
        assert [m.get("file") for m in scene.iter("model")] == [f"{HEAD_CAM_DIR}/{name}.xml"]
        assert [j.get("type") for j in scene.iter("joint")] == ["free"]
        assert not {"default", "tendon", "actuator", "sensor"} & {section.tag for section in scene}
    robot = (ASSETS_DIR / ROBOT_FILE).read_text()
    for cls in ("icub_right", "upper_body", "hand", "palm", "phalanx", "fingertip"):
        assert f'<default class="{cls}">' in robot


def test_editing_a_robot_class_once_changes_every_scene(tmp_path) -> None:
    """A MuJoCo user edits the fingertip class in the robot file: both scenes' five fingertips take the new friction,
    the phalanges keep theirs."""
    import shutil

    from envs import constants as C

    shutil.copytree(ASSETS_DIR / "icub", tmp_path / "icub")
    shutil.copytree(ASSETS_DIR / HEAD_CAM_DIR, tmp_path / HEAD_CAM_DIR)
    robot = tmp_path / ROBOT_FILE
    text = robot.read_text()
    assert text.count('friction="3.5"') == 1
    robot.write_text(text.replace('friction="3.5"', 'friction="2.5"'))
    for name in ("004_sugar_box", "035_power_drill"):
        shutil.copy(ASSETS_DIR / f"scene_{name}.xml", tmp_path)
        model = load_xml(tmp_path / f"scene_{name}.xml")
        assert [model.geom(g).friction[0] for g in C.FINGERTIP_GEOMS] == [2.5] * 5
        assert model.geom("r_hand_index_2_collision").friction[0] == 1.0


def test_committed_files_equal_a_fresh_export() -> None:
    """What ``python -m envs.export_assets --check`` checks: the bytes of the robot, the scenes and their meshes."""
    from envs.export_assets import differing, scene_files

    for name in ("004_sugar_box", "006_mustard_bottle_mesh"):
        files = scene_files(name)
        assert {ROBOT_FILE, f"scene_{name}.xml", f"{HEAD_CAM_DIR}/{name}.xml"} <= set(files)
        assert differing(files, ASSETS_DIR) == []


def test_a_hand_edited_robot_file_differs_from_the_code(tmp_path) -> None:
    import shutil

    from envs.export_assets import differing, scene_files

    shutil.copytree(ASSETS_DIR / "icub", tmp_path / "icub")
    robot = tmp_path / ROBOT_FILE
    robot.write_text(robot.read_text().replace('friction="3.5"', 'friction="2.5"'))
    files = {k: v for k, v in scene_files("004_sugar_box").items() if k.startswith("icub/")}
    assert differing(files, tmp_path) == [ROBOT_FILE]


@pytest.mark.parametrize("name", REAL_OBJECTS)
def test_real_object_ships_with_licence_and_rests_upright(name: str) -> None:
    folder = OBJECTS_DIR / name
    assert "Attribution 4.0 International" in (folder / "LICENSE.txt").read_text()
    meta = json.loads((folder / "object.json").read_text())
    obj = get_object(name)
    assert obj.mass == meta["mass"] and obj.visual is not None and 1 <= len(obj.meshes) <= 16
    model = build_scene(obj)
    assert model.body_subtreemass[model.body(name).id] == pytest.approx(meta["mass"], rel=1e-6)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    z0 = data.body(name).xpos[2]
    mujoco.mj_step(model, data, nstep=200)  # 1 s on the table
    assert abs(data.body(name).xpos[2] - z0) < 0.005


def test_potted_meat_can_stands_on_its_base() -> None:
    """The can's file is glTF (+Y up): it stands 8.4 cm tall (lying on its side it would be 5.7 cm)."""
    assert get_object("010_potted_meat_can_mesh").extents[2] == pytest.approx(0.084, abs=1e-3)


def test_importer_honours_gltf_y_up_and_obj_z_up(ycb_mesh_dir) -> None:
    from envs.mesh_import import load_resting_mesh

    can = load_resting_mesh(ycb_mesh_dir / "010_potted_meat_can_textured.gltf")
    assert can.extents[2] == pytest.approx(0.084, abs=1e-3)
    np.testing.assert_allclose(np.sort(can.extents[:2]), [0.057, 0.101], atol=1.5e-3)
    assert load_resting_mesh(ycb_mesh_dir / "004_sugar_box_textured.obj").extents[2] == pytest.approx(0.176, abs=2e-3)
    # Forcing +Z up on the glTF lays the can on its side, as the old importer did.
    assert load_resting_mesh(ycb_mesh_dir / "010_potted_meat_can_textured.gltf", up_axis="+z").extents[2] < 0.06


def test_icub_meshes_ship_with_their_licence() -> None:
    readme = (ASSETS_DIR / "icub" / "README.md").read_text()
    assert "CC BY-SA 4.0" in readme and "icub-models" in readme
    assert "Attribution-ShareAlike 4.0 International" in (ASSETS_DIR / "icub" / "LICENSE").read_text()
