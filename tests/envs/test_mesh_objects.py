"""Objects as users bring them (a mesh file and its mass) and resets that find no reachable grasp."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from envs import ICubGraspEnv
from envs.errors import GpaynError
from envs.objects import resolve_object


@pytest.fixture(scope="module")
def box_obj(tmp_path_factory) -> Path:
    """A 5 x 6 x 9 cm box as an OBJ file (CoACD decomposes it in well under a second)."""
    import trimesh

    path = tmp_path_factory.mktemp("mesh") / "tea box.obj"
    trimesh.creation.box(extents=(0.05, 0.06, 0.09)).export(path)
    return path


def test_mesh_file_becomes_an_object_with_the_given_mass(box_obj: Path, tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("GPAYN_CACHE", str(tmp_path))
    env = ICubGraspEnv(object=str(box_obj), object_mass=0.25, grasp_generator="true_pose")
    try:
        assert env.object.name == "tea_box_mesh"
        np.testing.assert_allclose(env.object.extents, (0.05, 0.06, 0.09), atol=1e-6)
        assert env.model.body_subtreemass[env.model.body("tea_box_mesh").id] == pytest.approx(0.25)
        obs, info = env.reset(seed=0)
        assert info["grasp_found"]
        assert list(tmp_path.glob("meshes/*.npz")), "the decomposition is cached"
    finally:
        env.close()


@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"object": "tea.obj"}, "mesh file not found"),
    ({"object": "banana"}, "004_sugar_box_mesh"),
    ({"object": "004_sugar_box", "object_mass": -1.0}, "positive number of kg"),
])
def test_bad_objects_are_refused_with_a_message(kwargs: dict, needle: str) -> None:
    with pytest.raises(GpaynError, match=needle):
        ICubGraspEnv(**kwargs)


def test_mesh_file_without_mass_is_refused(box_obj: Path) -> None:
    with pytest.raises(GpaynError, match="give its mass"):
        ICubGraspEnv(object=str(box_obj))


def test_named_object_mass_can_be_replaced() -> None:
    assert resolve_object("010_potted_meat_can_mesh", 0.5).mass == 0.5
    assert resolve_object("010_potted_meat_can_mesh").mass == 0.370


def test_no_reachable_grasp_is_a_failed_episode_not_an_exception(sugar_env, monkeypatch) -> None:
    """After ``max_reset_attempts`` object poses without a reachable grasp, reset returns and the episode ends at its
    first step, truncated, with cause ``no_reachable_grasp`` (the old env raised out of reset)."""
    from envs.grasping import NoGraspFound

    def propose(scene):  # noqa: ANN001, ANN202
        raise NoGraspFound("test: nothing reachable")

    monkeypatch.setattr(sugar_env.generator, "propose", propose)
    monkeypatch.setattr(sugar_env.config, "max_reset_attempts", 2)
    obs, info = sugar_env.reset(seed=3)
    assert not info["grasp_found"] and info["grasp_score"] == -np.inf
    assert sugar_env.observation_space.contains(obs)
    qpos = sugar_env.data.qpos.copy()
    obs2, reward, terminated, truncated, step_info = sugar_env.step(sugar_env.action_space.sample())
    assert (reward, terminated, truncated) == (0.0, False, True)
    assert step_info["cause"] == "no_reachable_grasp" and not step_info["is_success"]
    np.testing.assert_array_equal(sugar_env.data.qpos, qpos)  # nothing was simulated
    monkeypatch.undo()
    _, info = sugar_env.reset(seed=0)  # the next reset is an ordinary one again
    assert info["grasp_found"]
    assert sugar_env.step(np.zeros(sugar_env.action_space.shape))[4]["cause"] is None
