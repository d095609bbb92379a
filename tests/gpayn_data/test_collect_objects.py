"""``collect`` and ``train`` with the objects users bring (real meshes by name, mesh files with a mass), and a
reset without a reachable grasp recorded as a failed episode instead of an exception."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from gpayn_data import episodes
from gpayn_data.collect import main as collect

os.environ.setdefault("HF_HUB_OFFLINE", "1")
TINY = ["--generator", "true_pose", "--episodes", "1", "--max-episode-steps", "3"]


@pytest.fixture(scope="module")
def box_obj(tmp_path_factory) -> Path:
    import trimesh

    path = tmp_path_factory.mktemp("mesh") / "box.obj"
    trimesh.creation.box(extents=(0.05, 0.06, 0.09)).export(path)
    return path


def test_collect_takes_a_mesh_file_and_its_mass(box_obj: Path, tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("GPAYN_CACHE", str(tmp_path / "cache"))
    root = tmp_path / "ds"
    assert collect(["--repo", "local/box", "--root", str(root), "--object", str(box_obj), "--object-mass", "0.3",
                    *TINY]) == 0
    table = episodes(root=root)
    assert list(table["object"]) == ["box_mesh"] and list(table["length"]) == [3]
    # render/enrich rebuild the object from the file and mass the collection recorded, and replay it exactly
    from gpayn_data.render import load_episode, replay

    ep = load_episode(root, 0)
    assert (ep.object, ep.object_source, ep.object_mass) == ("box_mesh", str(box_obj.resolve()), 0.3)
    assert replay(ep)["cause"] == table["cause"][0]  # raises ReplayDivergence at a state that differs


def test_collect_takes_a_real_mesh_by_name(tmp_path: Path) -> None:
    root = tmp_path / "ds"
    assert collect(["--repo", "local/can", "--root", str(root), "--object", "010_potted_meat_can_mesh", *TINY]) == 0
    assert list(episodes(root=root)["object"]) == ["010_potted_meat_can_mesh"]


@pytest.mark.parametrize(("extra", "needle"), [
    (["--object", "BOX"], "give its mass"),
    (["--object", "nope.obj", "--object-mass", "0.3"], "mesh file not found"),
    (["--object", "004_sugar_box", "--object-mass", "0.3"], "mesh files only"),
    (["--object", "BOX", "--object-mass", "0"], "positive number of kg"),
])
def test_collect_bad_object_exits_2_with_one_line(extra: list[str], needle: str, box_obj: Path, tmp_path: Path,
                                                   capsys) -> None:
    extra = [str(box_obj) if e == "BOX" else e for e in extra]
    assert collect(["--repo", "local/x", "--root", str(tmp_path / "ds"), *extra, *TINY]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1
    assert not (tmp_path / "ds").exists()


def test_collect_records_an_unreachable_pose_as_a_failed_episode(tmp_path: Path, monkeypatch) -> None:
    from envs.grasping import NoGraspFound
    from envs.grasping.true_pose import TruePoseGenerator

    def propose(self, scene):  # noqa: ANN001, ANN202
        raise NoGraspFound("test: nothing reachable")

    monkeypatch.setattr(TruePoseGenerator, "propose", propose)
    root = tmp_path / "ds"
    assert collect(["--repo", "local/none", "--root", str(root), "--object", "004_sugar_box", *TINY,
                    "--episodes", "2"]) == 0
    table = episodes(root=root)
    assert list(table["cause"]) == ["no_reachable_grasp"] * 2
    assert list(table["length"]) == [1, 1] and not table["success"].any()


def test_train_takes_a_mesh_file_and_its_mass(box_obj: Path, capsys) -> None:
    from gpayn_policies.train import build_config, main
    from gpayn_policies.trainer import env_kwargs

    cfg = build_config(["--method", "sac", "--obs", "state", "--object", str(box_obj), "--object-mass", "0.3"])
    assert env_kwargs(cfg)["object"] == str(box_obj.resolve()) and env_kwargs(cfg)["object_mass"] == 0.3
    assert main(["--method", "sac", "--obs", "state", "--object", str(box_obj)]) == 2
    assert "give its mass" in capsys.readouterr().err
