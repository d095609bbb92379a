"""``assets/`` is data the code regenerates: every committed scene compiles to the model the env builds, the real
YCB objects ship with their licence, and the importer honours the mesh formats' conventions."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from envs.assets import ASSETS_DIR, OBJECTS_DIR, shipped_objects
from envs.objects import get_object, object_names
from envs.scene import build_scene

REAL_OBJECTS = ("004_sugar_box_mesh", "006_mustard_bottle_mesh", "010_potted_meat_can_mesh")
ARRAYS = ("body_mass", "body_pos", "body_quat", "body_inertia", "geom_type", "geom_size", "geom_pos", "geom_quat",
          "geom_group", "geom_contype", "geom_conaffinity", "geom_friction", "jnt_type", "jnt_range", "dof_damping",
          "actuator_gainprm", "actuator_ctrlrange", "mesh_vertnum", "tendon_stiffness", "cam_fovy")


def test_every_named_object_has_a_committed_scene() -> None:
    assert set(REAL_OBJECTS) <= set(shipped_objects())
    assert sorted(p.name for p in ASSETS_DIR.glob("scene_*.xml")) == [f"scene_{n}.xml" for n in object_names()]


@pytest.mark.parametrize("name", ["004_sugar_box", "035_power_drill", "010_potted_meat_can_mesh"])
def test_committed_scene_compiles_to_the_code_built_model(name: str) -> None:
    built = build_scene(get_object(name))
    loaded = mujoco.MjModel.from_xml_path(str(ASSETS_DIR / f"scene_{name}.xml"))
    for n in ("nbody", "ngeom", "njnt", "nu", "nmesh", "ntendon", "ncam", "nlight"):
        assert getattr(loaded, n) == getattr(built, n), n
    assert [loaded.body(i).name for i in range(loaded.nbody)] == [built.body(i).name for i in range(built.nbody)]
    for key in ARRAYS:  # to_xml writes 6 significant digits
        np.testing.assert_allclose(getattr(loaded, key), getattr(built, key), rtol=2e-5, atol=2e-6, err_msg=key)
    assert loaded.opt.timestep == built.opt.timestep and loaded.opt.cone == built.opt.cone


def test_committed_files_equal_a_fresh_export() -> None:
    """What ``python -m envs.export_assets --check`` checks: the bytes of the scenes and of the meshes they use."""
    from envs.export_assets import differing, scene_files

    for name in ("004_sugar_box", "006_mustard_bottle_mesh"):
        assert differing(scene_files(name), ASSETS_DIR) == []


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
