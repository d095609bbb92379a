"""The local hub on real folders and real git: push two revisions, pull each back byte-identical, and the refusals."""

from __future__ import annotations

import json
import os
import random
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from envs.errors import GpaynError
from gpayn_data import hub as H
from gpayn_data.hub import HubError

REPO_ROOT = Path(__file__).resolve().parents[2]
SCRATCH = ("images/", "__pycache__/", ".cache/")  # what a push must leave out in the trees built below

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="the local hub needs git")


def tree(root: Path) -> dict[str, bytes]:
    """Relative posix path -> bytes of every file under ``root`` but a pull's record of its revision."""
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and p.name != H.REVISION_FILE}


def record(root: Path) -> tuple[str, str, str]:
    """(repo_id, repo_type, revision) that a pull recorded at ``root``."""
    data = json.loads((root / H.REVISION_FILE).read_text())
    return data["repo_id"], data["repo_type"], data["revision"]


def pushed_view(root: Path) -> dict[str, bytes]:
    """What a push of ``root`` should record: the tree minus scratch directories."""
    return {k: v for k, v in tree(root).items() if not any(k.startswith(s) or f"/{s}" in k for s in SCRATCH)}


def write(path: Path, data: bytes | str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data.encode() if isinstance(data, str) else data)


@pytest.fixture
def hub_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    # Point the env var somewhere else so that a call forgetting hub= would be noticed.
    monkeypatch.setenv("GPAYN_HUB", str(tmp_path / "env-hub-must-stay-unused"))
    return tmp_path / "hub"


@pytest.fixture
def src(tmp_path: Path) -> Path:
    """A LeRobot-ish dataset folder with binary data, nested dirs, an executable and scratch to exclude."""
    root = tmp_path / "src"
    rng = random.Random(0)
    write(root / "meta" / "info.json", '{"codebase_version": "v3.0", "fps": 30}\n')
    write(root / "meta" / "episodes" / "chunk-000" / "file-000.parquet", rng.randbytes(300_000))
    write(root / "data" / "chunk-000" / "file-000.parquet", rng.randbytes(1_000_000))
    write(root / "videos" / "observation.images.head" / "chunk-000" / "file-000.mp4", rng.randbytes(2_000_000))
    write(root / "all_bytes.bin", bytes(range(256)) * 4 + b"line\r\nend\n")
    # git attributes/ignores in the folder must not change what is stored (no filters, no ignore rules).
    write(root / ".gitattributes", "* text eol=crlf\n*.bin filter=lfs diff=lfs merge=lfs -text\n")
    write(root / ".gitignore", "*.parquet\n*.bin\n")
    write(root / "run.sh", "#!/bin/sh\necho hi\n")
    (root / "run.sh").chmod(0o755)
    write(root / "images" / "observation.images.head" / "episode-000000" / "frame-000000.png", b"\x89PNG scratch")
    write(root / "meta" / "__pycache__" / "x.cpython-311.pyc", b"bytecode")
    write(root / ".cache" / "huggingface" / "lock", b"")
    return root


def test_push_pull_two_revisions_byte_identical(src: Path, hub_dir: Path, tmp_path: Path) -> None:
    rev1_expected = pushed_view(src)
    assert "images/observation.images.head/episode-000000/frame-000000.png" not in rev1_expected
    assert H.push(src, "gpayn/sugar_box", hub=hub_dir, message="first") == "v1"

    # Modify, add (in a new nested dir), delete a file and a whole directory.
    write(src / "meta" / "info.json", '{"codebase_version": "v3.0", "fps": 15}\n')
    write(src / "data" / "chunk-001" / "deep" / "file-000.parquet", random.Random(1).randbytes(500_000))
    (src / "all_bytes.bin").unlink()
    shutil.rmtree(src / "videos")
    rev2_expected = pushed_view(src)
    assert H.push(src, "gpayn/sugar_box", hub=hub_dir) == "v2"

    out1 = H.pull("gpayn/sugar_box", revision="v1", dest=tmp_path / "out1", hub=hub_dir)
    out2 = H.pull("gpayn/sugar_box", revision="v2", dest=tmp_path / "out2", hub=hub_dir)
    (tmp_path / "empty").mkdir()
    latest = H.pull("gpayn/sugar_box", dest=tmp_path / "empty", hub=hub_dir)  # an empty dest is fine
    nested = H.pull("gpayn/sugar_box", revision="latest", dest=tmp_path / "a" / "b", hub=hub_dir)
    got1, got2 = tree(out1), tree(out2)
    assert sorted(got1) == sorted(rev1_expected) and got1 == rev1_expected
    assert sorted(got2) == sorted(rev2_expected) and got2 == rev2_expected
    assert tree(latest) == tree(nested) == rev2_expected
    assert record(out1) == ("gpayn/sugar_box", "dataset", "v1") and record(latest) == record(out2)  # latest -> v2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "empty", "hub", "out1", "out2", "src"]  # no leftovers
    assert os.access(out1 / "run.sh", os.X_OK) and not os.access(out1 / "meta" / "info.json", os.X_OK)

    revs = H.list_revisions("gpayn/sugar_box", hub=hub_dir)
    assert [r.name for r in revs] == ["v1", "v2"]
    assert revs[0].message == "first" and revs[0].files == len(rev1_expected)
    assert revs[1].total_bytes == sum(map(len, rev2_expected.values()))
    assert revs[0].commit != revs[1].commit
    [info] = H.list_repos(hub=hub_dir)
    assert (info.repo_id, info.repo_type, info.latest and info.latest.name) == ("gpayn/sugar_box", "dataset", "v2")
    assert not (tmp_path / "env-hub-must-stay-unused").exists()


def test_revisions_are_immutable_and_named(src: Path, hub_dir: Path) -> None:
    H.push(src, "ns/ds", hub=hub_dir)
    H.push(src, "ns/ds", hub=hub_dir)  # same content still makes a new revision
    with pytest.raises(HubError, match=r"'v1'.*already exists.*v1, v2") as exc:
        H.push(src, "ns/ds", hub=hub_dir, revision="v1")
    assert isinstance(exc.value, GpaynError) and "\n" not in str(exc.value)
    assert H.push(src, "ns/ds", hub=hub_dir, revision="release-1") == "release-1"
    assert H.push(src, "ns/ds", hub=hub_dir) == "v3"
    with pytest.raises(HubError, match="already exists"):
        H.push(src, "ns/ds", hub=hub_dir, revision="release-1")
    for bad in ("latest", "", "a..b", "x.lock", "-x", "a/b", "sp ace"):
        with pytest.raises(HubError, match="invalid revision"):
            H.push(src, "ns/ds", hub=hub_dir, revision=bad)
    assert [r.name for r in H.list_revisions("ns/ds", hub=hub_dir)] == ["v1", "v2", "release-1", "v3"]
    # Models live beside datasets under their own type; a same-named dataset is a different repo.
    assert H.push(src, "ns/ds", hub=hub_dir, repo_type="model") == "v1"
    assert [(r.repo_type, r.repo_id) for r in H.list_repos(hub=hub_dir)] == [("dataset", "ns/ds"), ("model", "ns/ds")]
    assert [r.repo_type for r in H.list_repos(hub=hub_dir, repo_type="model")] == ["model"]


def test_pull_refusals_name_what_exists(src: Path, hub_dir: Path, tmp_path: Path) -> None:
    v1 = pushed_view(src)
    H.push(src, "ns/ds", hub=hub_dir)
    (src / "all_bytes.bin").unlink()
    v2 = pushed_view(src)
    H.push(src, "ns/ds", hub=hub_dir)
    with pytest.raises(HubError, match=r"unknown revision 'v7'.*known revisions: v1, v2 \(latest v2\)"):
        H.pull("ns/ds", revision="v7", dest=tmp_path / "x", hub=hub_dir)
    with pytest.raises(HubError, match=r"no dataset repo 'ns/other'.*known dataset repos: ns/ds"):
        H.pull("ns/other", dest=tmp_path / "x", hub=hub_dir)
    with pytest.raises(HubError, match="a dataset repo of that name exists"):
        H.pull("ns/ds", dest=tmp_path / "x", hub=hub_dir, repo_type="model")
    assert not (tmp_path / "x").exists()

    dest = tmp_path / "dest"
    write(dest / "mine.txt", "user data")
    with pytest.raises(HubError, match="not empty"):
        H.pull("ns/ds", revision="v1", dest=dest, hub=hub_dir)
    assert tree(dest) == {"mine.txt": b"user data"}

    # overwrite: the revision's files land and the user's file stays; a file an earlier pull left (all_bytes.bin,
    # in v1 but not v2) is removed because the hub still holds it, while an unknown extra file is only kept.
    H.pull("ns/ds", revision="v1", dest=dest, hub=hub_dir, overwrite=True)
    assert tree(dest) == {**v1, "mine.txt": b"user data"}
    write(dest / "meta" / "info.json", "edited by the user")
    H.pull("ns/ds", revision="v2", dest=dest, hub=hub_dir, overwrite=True)
    assert tree(dest) == {**v2, "mine.txt": b"user data"}


def test_bad_input_is_refused(src: Path, hub_dir: Path, tmp_path: Path) -> None:
    for bad in ("noslash", "a/b/c", "../x", "ns/..", "ns/.hidden", "ns/na me", "", "ns/", "/x", "ns/ü"):
        with pytest.raises(HubError, match="invalid repo id"):
            H.push(src, bad, hub=hub_dir)
    with pytest.raises(HubError, match="invalid repo id"):
        H.pull("../../etc", dest=tmp_path / "x", hub=hub_dir)
    with pytest.raises(HubError, match="unknown repo type 'datasets'; valid choices: dataset, model"):
        H.push(src, "ns/ds", hub=hub_dir, repo_type="datasets")  # type: ignore[arg-type]
    with pytest.raises(HubError, match="not a directory"):
        H.push(tmp_path / "missing", "ns/ds", hub=hub_dir)
    write(tmp_path / "scratch_only" / "images" / "a.png", b"x")
    with pytest.raises(HubError, match="no files left"):
        H.push(tmp_path / "scratch_only", "ns/ds", hub=hub_dir)
    assert not hub_dir.exists()  # refusals leave nothing behind


def test_resolve_and_hub_root(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    assert H.resolve("ns/name@v2") == ("ns/name", "v2")
    assert H.resolve("ns/name") == ("ns/name", "latest")
    assert H.resolve("ns/name@latest") == ("ns/name", "latest")
    for bad in ("ns/name@", "ns@v1", "ns/name@a b"):
        with pytest.raises(HubError):
            H.resolve(bad)
    monkeypatch.setenv("GPAYN_HUB", str(tmp_path / "env"))
    assert H.hub_root(tmp_path / "flag") == tmp_path / "flag"
    assert H.hub_root() == tmp_path / "env"
    monkeypatch.delenv("GPAYN_HUB")
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    assert H.hub_root() == Path("~/.cache/gpayn/hub").expanduser()


def test_git_is_isolated_and_the_repository_is_the_only_index(src: Path, hub_dir: Path, tmp_path: Path,
                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    # A caller's GIT_DIR / work tree must not leak into the hub's git calls.
    monkeypatch.setenv("GIT_DIR", str(tmp_path / "not-a-repo"))
    monkeypatch.setenv("GIT_WORK_TREE", str(tmp_path))
    H.push(src, "ns/ds", hub=hub_dir, message="one")
    H.push(src, "ns/ds", hub=hub_dir, revision="two")
    repo = hub_dir / "datasets" / "ns" / "ds"
    assert sorted(p.name for p in repo.iterdir() if not p.name.startswith(".")) == ["repo.git"]  # no second index
    revs = H.list_revisions("ns/ds", hub=hub_dir)
    assert [(r.name, r.message) for r in revs] == [("v1", "one"), ("two", "")]
    assert revs[0].files == len(pushed_view(src)) and revs[0].source == str(src.resolve())
    out = H.pull("ns/ds", revision="two", dest=tmp_path / "out", hub=hub_dir)
    assert tree(out) == pushed_view(src) and record(out) == ("ns/ds", "dataset", "two")
    # A pulled folder pushed again carries no stale record of where it came from.
    assert H.push(out, "ns/ds", hub=hub_dir) == "v2"
    again = H.pull("ns/ds", dest=tmp_path / "again", hub=hub_dir)
    assert tree(again) == pushed_view(src) and record(again) == ("ns/ds", "dataset", "v2")


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "gpayn_data.hub", *args], capture_output=True, text=True,
                          cwd=REPO_ROOT, timeout=60)


def test_cli_push_list_pull_and_exit_codes(src: Path, hub_dir: Path, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    expected = pushed_view(src)
    res = run_cli("push", str(src), "ns/cli", "--hub", str(hub_dir), "--message", "from cli")
    assert res.returncode == 0, res.stderr
    assert "ns/cli@v1" in res.stdout
    res = run_cli("list", "--hub", str(hub_dir))
    assert res.returncode == 0, res.stderr
    assert "ns/cli" in res.stdout and "v1 (latest)" in res.stdout and "REVISION" in res.stdout
    res = run_cli("pull", "ns/cli@v1", "--dest", str(tmp_path / "out"), "--hub", str(hub_dir))
    assert res.returncode == 0, res.stderr
    assert tree(tmp_path / "out") == expected and record(tmp_path / "out") == ("ns/cli", "dataset", "v1")
    assert "pulled dataset ns/cli@v1" in res.stdout
    res = run_cli("pull", "not-a-repo-id", "--dest", str(tmp_path / "y"), "--hub", str(hub_dir))
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr.startswith("error: invalid repo id") and len(res.stderr.splitlines()) == 1, res.stderr

    # The rest in-process (same main(), without an interpreter start-up per call).
    capsys.readouterr()
    assert H.main(["push", str(src), "ns/cli", "--hub", str(hub_dir), "--revision", "final"]) == 0
    assert H.main(["list", "ns/cli", "--hub", str(hub_dir)]) == 0
    assert "final (latest)" in capsys.readouterr().out
    for bad in (["push", str(src), "ns/cli", "--revision", "v1", "--hub", str(hub_dir)],  # immutable
                ["pull", "ns/cli@v9", "--dest", str(tmp_path / "z"), "--hub", str(hub_dir)],  # unknown revision
                ["pull", "ns/cli", "--dest", str(tmp_path / "out"), "--hub", str(hub_dir)],  # non-empty dest
                ["list", "ns/none", "--hub", str(hub_dir)],  # unknown repo
                ["push", str(tmp_path / "missing"), "ns/cli", "--hub", str(hub_dir)],  # no such folder
                ["pull", "ns/cli"],  # argparse: --dest missing
                ["push", str(src), "ns/cli", "--type", "checkpoint"]):  # argparse: bad choice
        assert H.main(bad) == 2, bad
        err = capsys.readouterr().err
        assert err.startswith("error: ") and len(err.splitlines()) == 1 and "Traceback" not in err, (bad, err)
    assert tree(tmp_path / "out") == expected


def test_cli_list_shows_revisions(src: Path, hub_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    H.push(src, "ns/ds", hub=hub_dir, message="first cut")
    H.push(src, "ns/ds", hub=hub_dir, revision="rc1")
    capsys.readouterr()
    assert H.main(["list", "ns/ds", "--hub", str(hub_dir)]) == 0
    out = capsys.readouterr().out
    assert "v1" in out and "rc1 (latest)" in out and "first cut" in out
    assert H.main(["list", "--hub", str(hub_dir), "--json"]) == 0
    [repo] = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in repo["revisions"]] == ["v1", "rc1"]


def test_symlinks_are_pushed_as_content(tmp_path: Path, hub_dir: Path) -> None:
    # Hugging Face cache snapshots are symlinks into a blob store: the hub must store the bytes, not the links.
    blobs, snap = tmp_path / "blobs", tmp_path / "snapshot"
    write(blobs / "abc", b"weights" * 1000)
    write(blobs / "cfg" / "config.json", "{}")
    snap.mkdir()
    (snap / "model.safetensors").symlink_to(blobs / "abc")
    (snap / "conf").symlink_to(blobs / "cfg", target_is_directory=True)
    H.push(snap, "ns/ckpt", repo_type="model", hub=hub_dir)
    out = H.pull("ns/ckpt", repo_type="model", dest=tmp_path / "out", hub=hub_dir)
    assert tree(out) == {"conf/config.json": b"{}", "model.safetensors": b"weights" * 1000}
    assert not any(p.is_symlink() for p in out.rglob("*"))
    (blobs / "cfg" / "loop").symlink_to(blobs, target_is_directory=True)
    with pytest.raises(HubError, match="loops back"):
        H.push(snap, "ns/ckpt", repo_type="model", hub=hub_dir)


def test_corrupt_store_is_an_internal_error(src: Path, hub_dir: Path, tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    H.push(src, "ns/ds", hub=hub_dir)
    objects = hub_dir / "datasets" / "ns" / "ds" / "repo.git" / "objects"
    big = [p for p in objects.glob("??/*") if p.stat().st_size > 200_000]
    assert big, "expected the random parquet/mp4 blobs as loose objects"
    for p in big:
        p.chmod(0o644)
        p.unlink()
    with pytest.raises(H.HubStorageError):
        H.pull("ns/ds", dest=tmp_path / "out", hub=hub_dir)
    assert not (tmp_path / "out").exists() and list(tmp_path.glob(".out.pull-*")) == []  # nothing half-written
    capsys.readouterr()
    assert H.main(["pull", "ns/ds", "--dest", str(tmp_path / "out"), "--hub", str(hub_dir)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("internal error: ") and len(err.splitlines()) == 1


def test_remote_push_is_a_thin_wrapper(src: Path, hub_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Offline stand-in for huggingface_hub: checks the wiring only (the real endpoint is not exercised)."""
    import huggingface_hub

    calls: list[tuple[str, dict]] = []

    class FakeApi:
        def __init__(self, endpoint: str) -> None:
            calls.append(("init", {"endpoint": endpoint}))

        def create_repo(self, repo_id: str, **kw: object) -> None:
            calls.append(("create_repo", {"repo_id": repo_id, **kw}))

        def list_repo_refs(self, repo_id: str, **kw: object) -> object:
            return type("Refs", (), {"tags": [type("Tag", (), {"name": "v1"})()]})()

        def upload_folder(self, **kw: object) -> object:
            calls.append(("upload_folder", kw))
            return type("Commit", (), {"oid": "abc123"})()

        def create_tag(self, repo_id: str, **kw: object) -> None:
            calls.append(("create_tag", {"repo_id": repo_id, **kw}))

    monkeypatch.setattr(huggingface_hub, "HfApi", FakeApi)
    monkeypatch.delenv("GPAYN_HUB_ENDPOINT", raising=False)
    monkeypatch.delenv("HF_ENDPOINT", raising=False)
    with pytest.raises(HubError, match="GPAYN_HUB_ENDPOINT"):
        H.push(src, "ns/ds", hub=hub_dir, remote=True)
    monkeypatch.setenv("GPAYN_HUB_ENDPOINT", "http://hub.invalid")
    with pytest.raises(HubError, match="already exists"):
        H.push(src, "ns/ds", hub=hub_dir, remote=True, revision="v1")
    assert H.push(src, "ns/ds", hub=hub_dir, remote=True, message="m") == "v2"
    by_name = dict(calls)
    assert by_name["init"] == {"endpoint": "http://hub.invalid"}
    upload = by_name["upload_folder"]
    assert (upload["folder_path"], upload["repo_type"], upload["delete_patterns"]) == (src, "dataset", "*")
    assert "images/*" in upload["ignore_patterns"] and "*/__pycache__/*" in upload["ignore_patterns"]
    assert by_name["create_tag"] == {"repo_id": "ns/ds", "tag": "v2", "revision": "abc123", "tag_message": "m",
                                     "repo_type": "dataset"}
    assert not hub_dir.exists()  # nothing local


def test_relative_hub_and_dest_paths(src: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # As gpayn_policies.checkpoint pulls into outputs/hub/<repo>@<rev> relative to the working directory.
    monkeypatch.chdir(tmp_path)
    assert H.push(Path("src"), "ns/rel", repo_type="model", hub="hub") == "v1"
    out = H.pull("ns/rel", revision="v1", dest=Path("outputs/hub/ns/rel@v1"), repo_type="model", hub="hub")
    assert tree(out) == pushed_view(src) and record(out) == ("ns/rel", "model", "v1")


def test_a_full_disk_during_a_push_keeps_every_revision_and_the_same_command_pushes(src: Path, hub_dir: Path,
                                                                                   tmp_path: Path) -> None:
    """A full disk as a push starts writing into the hub (``push:1``): one line, exit 1, the revisions there are
    unchanged and none was added; the same command then pushes the next revision."""
    from ..faults import assert_disk_full
    from ..faults import run_cli as run_with_fault

    assert H.push(src, "ns/full", hub=hub_dir) == "v1"
    argv = ["push", str(src), "ns/full", "--hub", str(hub_dir)]
    proc = run_with_fault("gpayn_data.hub", argv, cwd=REPO_ROOT, GPAYN_ENOSPC_AT="push:1")
    assert_disk_full(proc, hub_dir / "datasets/ns/full/repo.git", "rerun the same command to resume")
    assert [r.name for r in H.list_revisions("ns/full", hub=hub_dir)] == ["v1"]
    assert not list((hub_dir / "datasets/ns/full").glob(".push-*"))  # the staged copy is gone
    assert H.main(argv) == 0
    assert [r.name for r in H.list_revisions("ns/full", hub=hub_dir)] == ["v1", "v2"]
    for rev in ("v1", "v2"):
        assert tree(H.pull("ns/full", revision=rev, dest=tmp_path / rev, hub=hub_dir)) == pushed_view(src)
