"""The first step of every command that writes a dataset (``collect``, ``enrich``): fresh, leftover spool, foreign."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from envs.errors import GpaynError
from gpayn_data.collect import main as collect_main
from gpayn_data.metadata import COLLECTION_FILE
from gpayn_data.spool import EpisodeSpool, existing_collection

PACKAGE = Path(__file__).resolve().parents[2] / "gpayn_data"


def test_an_absent_or_empty_output_is_fresh_and_left_for_lerobot_to_create(tmp_path: Path) -> None:
    assert existing_collection(tmp_path / "absent", resume=False, run="run", choose="--root") is None
    (tmp_path / "empty").mkdir()
    assert existing_collection(tmp_path / "empty", resume=False, run="run", choose="--root") is None
    assert not (tmp_path / "empty").exists()  # LeRobot refuses to create into an existing (even empty) folder


def test_a_leftover_spool_is_kept_unless_resuming(tmp_path: Path) -> None:
    root = tmp_path / "ds"
    EpisodeSpool(root).dir.mkdir(parents=True)
    (EpisodeSpool(root).dir / "0000000.pkl").write_bytes(b"a finished episode")
    with pytest.raises(GpaynError, match=r"\.ds\.spool holds finished episodes of an interrupted enrich; pass "
                                         r"--resume"):
        existing_collection(root, resume=False, run="enrich", choose="--out-root")
    assert existing_collection(root, resume=True, run="enrich", choose="--out-root") is None
    assert (EpisodeSpool(root).dir / "0000000.pkl").read_bytes() == b"a finished episode"  # never touched


def test_a_foreign_folder_is_refused_and_a_gpayn_dataset_returns_its_record(tmp_path: Path) -> None:
    root = tmp_path / "ds"
    (root / "meta").mkdir(parents=True)
    (root / "notes.txt").write_text("mine")
    with pytest.raises(GpaynError, match=r"is not a gpayn dataset; choose another --root/--repo"):
        existing_collection(root, resume=True, run="run", choose="--root/--repo")
    (root / COLLECTION_FILE).write_text('{"config": {}, "runs": []}')
    assert existing_collection(root, resume=False, run="run", choose="--root") == {"config": {}, "runs": []}
    assert (root / "notes.txt").read_text() == "mine"


def test_collect_refuses_a_leftover_spool_with_one_line_and_exit_2(tmp_path: Path,
                                                                   capsys: pytest.CaptureFixture[str]) -> None:
    EpisodeSpool(tmp_path / "ds").dir.mkdir(parents=True)
    assert collect_main(["--repo", "local/t", "--root", str(tmp_path / "ds"), "--generator", "true_pose"]) == 2
    err = capsys.readouterr().err
    assert "holds finished episodes of an interrupted run" in err and len(err.splitlines()) == 1, err


def _imports(module: str) -> set[str]:
    tree = ast.parse((PACKAGE / f"{module}.py").read_text())
    return {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module} | {
        a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}


def test_no_import_cycle_between_collect_parallel_and_the_writer() -> None:
    # Imports go one way: collect -> parallel -> writer -> spool (function-level imports included).
    assert "gpayn_data.collect" not in _imports("parallel") | _imports("writer") | _imports("spool")
    assert "gpayn_data.parallel" not in _imports("writer") | _imports("spool")
    assert "gpayn_data.writer" not in _imports("spool")
