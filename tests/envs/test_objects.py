"""Proxies are dimension-true and carry the real masses; real YCB meshes import into a stable simulated object."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from envs import constants as C
from envs.errors import ModelBuildError
from envs.objects import PROXIES, get_object, import_mesh
from envs.scene import build_scene, build_scene_spec

REAL_MASSES = {"004_sugar_box": 0.514, "006_mustard_bottle": 0.603, "010_potted_meat_can": 0.370,
               "021_bleach_cleanser": 1.131, "035_power_drill": 0.895}
MESH_FILES = {"004_sugar_box": "004_sugar_box_textured.obj", "006_mustard_bottle": "006_mustard_bottle_textured.obj",
              "010_potted_meat_can": "010_potted_meat_can_textured.gltf"}


@pytest.mark.parametrize("name", sorted(PROXIES))
def test_proxy_mass_and_extents_in_simulation(name: str) -> None:
    obj = get_object(name)
    model = build_scene(obj)
    body = model.body(name).id
    assert model.body_subtreemass[body] == pytest.approx(REAL_MASSES[name], rel=1e-6)
    # The compiled geoms' axis-aligned bounding box equals the declared outer extents.
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for g in np.nonzero(model.geom_bodyid == body)[0]:
        aabb = model.geom_aabb[g]  # centre (3), half-size (3) in the geom frame
        rot = data.geom_xmat[g].reshape(3, 3)
        half = np.abs(rot) @ aabb[3:]
        centre = data.geom_xpos[g] + rot @ aabb[:3]
        lo, hi = np.minimum(lo, centre - half), np.maximum(hi, centre + half)
    np.testing.assert_allclose(hi - lo, obj.extents, atol=2e-3)
    assert lo[2] == pytest.approx(C.TABLE_TOP_Z, abs=1e-6) or lo[2] > C.TABLE_TOP_Z


@pytest.mark.parametrize("name", sorted(MESH_FILES))
def test_proxy_extents_match_real_mesh(name: str, ycb_mesh_dir) -> None:
    import trimesh

    mesh = trimesh.load(ycb_mesh_dir / MESH_FILES[name], force="mesh")
    real = np.sort(mesh.bounding_box_oriented.primitive.extents)
    proxy = np.sort(PROXIES[name].extents)
    np.testing.assert_allclose(proxy, real, rtol=0.10)


@pytest.mark.parametrize("name", ["004_sugar_box", "006_mustard_bottle"])
def test_imported_mesh_rests_on_the_table(name: str, ycb_mesh_dir) -> None:
    obj = import_mesh(ycb_mesh_dir / MESH_FILES[name], name=f"{name}_mesh", mass=REAL_MASSES[name], threshold=0.1)
    assert 1 <= len(obj.meshes) <= 16
    np.testing.assert_allclose(np.sort(obj.extents), np.sort(PROXIES[name].extents), rtol=0.10)
    model = build_scene_spec(obj).compile()
    assert model.body_subtreemass[model.body(obj.name).id] == pytest.approx(REAL_MASSES[name], rel=1e-6)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    z0 = data.body(obj.name).xpos[2]
    mujoco.mj_step(model, data, nstep=200)  # 1 s
    assert abs(data.body(obj.name).xpos[2] - z0) < 0.005
    assert np.linalg.norm(data.body(obj.name).cvel) < 0.05


def test_importer_rejects_missing_file(tmp_path) -> None:
    with pytest.raises(ModelBuildError, match="not found"):
        import_mesh(tmp_path / "nope.obj", mass=0.1)


def test_unknown_object_lists_choices() -> None:
    with pytest.raises(ValueError, match="004_sugar_box"):
        get_object("banana")
