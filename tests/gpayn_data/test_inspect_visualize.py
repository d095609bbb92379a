"""``inspect`` and ``visualize`` on real datasets recorded by the collect CLI, plus LeRobot's stock viewer on them.

Both datasets are collected once per module: a state-only one (3 true_pose episodes, seed 2 fails with
``moved_object`` so both outcomes are present) and an image one whose episodes are capped at a few steps, because the
head camera renders at ~4 frames/s on a CPU-only (llvmpipe) machine.
"""

from __future__ import annotations

import base64
import importlib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from gpayn_data import collect, inspect, visualize
from gpayn_data.metadata import episodes

os.environ.setdefault("HF_HUB_OFFLINE", "1")

STATE_REPO, IMAGE_REPO = "local/t_viz_state", "local/t_viz_images"
IMAGE_STEPS = 8
"""Episode cap of the image dataset [steps]."""


@pytest.fixture(scope="module")
def state_ds(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("viz") / "state"
    rc = collect.main(["--repo", STATE_REPO, "--root", str(root), "--generator", "true_pose", "--episodes", "3"])
    assert rc == 0
    return root


@pytest.fixture(scope="module")
def image_ds(tmp_path_factory: pytest.TempPathFactory) -> Path:

    root = tmp_path_factory.mktemp("viz") / "images"
    rc = collect.main(["--repo", IMAGE_REPO, "--root", str(root), "--generator", "true_pose", "--episodes", "2",
                       "--images", "--max-episode-steps", str(IMAGE_STEPS)])
    assert rc == 0
    return root


def _info_json(root: Path) -> dict:
    return json.loads((root / "meta/info.json").read_text())


def _one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ")
    return lines[0]


# --- inspect ---------------------------------------------------------------------------------------------------


def test_inspect_prints_the_dataset_counts(state_ds: Path, capsys: pytest.CaptureFixture[str]) -> None:
    table = episodes(root=state_ds)
    meta = _info_json(state_ds)
    n, frames, ok = len(table), int(table["length"].sum()), int(table["success"].sum())
    assert (n, frames) == (meta["total_episodes"], meta["total_frames"]) == (3, frames)

    assert inspect.main([STATE_REPO, "--root", str(state_ds)]) == 0
    out = capsys.readouterr().out
    assert f"episodes: {n}  frames: {frames}" in out
    assert f"success: {ok}/{n}" in out
    row = next(line for line in out.splitlines() if "004_sugar_box" in line)
    assert re.search(rf"true_pose\s*│\s*{n}\s*│\s*{ok}\s*│", row), row
    for text in ("observation.state", "float32", "(32,)", "observation.environment_state", "(13,)",
                 "next.observation.state", "next.observation.environment_state", "v3.0", "collection runs"):
        assert text in out


def test_inspect_info_versions_and_hub_revision(state_ds: Path, tmp_path: Path) -> None:
    root = tmp_path / "copy"
    shutil.copytree(state_ds, root)
    d = inspect.info(STATE_REPO, root)
    assert d["versions"]["codebase_version"] == "v3.0"
    assert d["versions"]["format_version"] == 3
    assert d["versions"]["collection_runs"] == 1
    assert d["versions"]["code_version"].startswith("0.")
    assert d["versions"]["hub_revision"] is None
    feats = {f["name"]: (f["dtype"], f["shape"]) for f in d["features"]}
    assert feats["observation.state"] == ("float32", [32]) and feats["observation.environment_state"] == (
        "float32", [13]) and not any(k.startswith("episode.") for k in feats)
    assert d["size_mb"] > 0 and json.dumps(d)  # JSON-serialisable
    # A pull records its revision and inspect shows it.
    from gpayn_data import hub

    assert hub.push(root, STATE_REPO, hub=tmp_path / "hub") == "v1"
    pulled = hub.pull(STATE_REPO, dest=tmp_path / "pulled", hub=tmp_path / "hub")
    assert inspect.info(STATE_REPO, pulled)["versions"]["hub_revision"] == f"{STATE_REPO}@v1"
    assert f"{STATE_REPO}@v1" in inspect.summary_text(inspect.info(STATE_REPO, pulled))


@pytest.mark.parametrize("case", ["unknown_repo", "missing_root", "not_a_dataset", "broken_info"])
def test_inspect_bad_input_exits_2_with_one_line(case: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("HF_LEROBOT_HOME", raising=False)
    args = {"unknown_repo": ["local/nope"], "missing_root": ["local/x", "--root", str(tmp_path / "missing")],
            "not_a_dataset": ["local/x", "--root", str(tmp_path)],
            "broken_info": ["local/x", "--root", str(tmp_path / "broken")]}[case]
    (tmp_path / "broken/meta").mkdir(parents=True)
    (tmp_path / "broken/meta/info.json").write_text("{not json")
    assert inspect.main(args) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    _one_error_line(captured.err)


# --- visualize -------------------------------------------------------------------------------------------------


def _check_report(html_path: Path, expect_camera: bool) -> dict[str, Image.Image]:
    html = html_path.read_text()
    for anchor in ("overview", "success", "lengths", "curves", "camera", "failure-causes"):
        assert f'<section id="{anchor}">' in html
    pngs = {p.name: p for p in html_path.parent.glob("*.png")}
    expected = {"success_by_group.png", "episode_lengths.png", "reward_curves.png", "height_and_return.png"}
    assert expected <= set(pngs)
    assert any(n.startswith("camera_episode_") for n in pngs) == expect_camera
    embedded = re.findall(r'src="data:image/png;base64,([^"]+)"', html)
    assert len(embedded) == len(pngs)
    files = {p.read_bytes() for p in pngs.values()}
    assert {base64.b64decode(e) for e in embedded} == files, "the HTML must inline exactly the saved PNGs"
    images = {}
    for name, p in pngs.items():
        with Image.open(p) as im:
            im.verify()
        im = Image.open(p).convert("RGB")
        a = np.asarray(im, dtype=float)
        assert im.width >= 300 and im.height >= 200, name
        # Axes, ticks and titles are grey-scale; data (bars, curves, camera frames) is coloured. An empty chart
        # has no coloured pixels at all.
        coloured = (a.max(axis=-1) - a.min(axis=-1) > 60).mean()
        assert coloured > 0.001, f"{name} has no plotted data ({coloured:.4f} coloured)"
        images[name] = im
    return images


def test_visualize_writes_report_with_sections_and_pngs(state_ds: Path, tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "report"
    assert visualize.main([STATE_REPO, "--root", str(state_ds), "--out", str(out), "--episode", "2"]) == 0
    printed = capsys.readouterr().out.strip()
    assert printed == str(out / "report.html")
    _check_report(out / "report.html", expect_camera=False)
    html = (out / "report.html").read_text()
    assert "no camera images stored" in html
    # one success and one failure of the pair, replayed into MP4s and inlined
    videos = re.findall(r'<video controls muted width="480" src="data:video/mp4;base64,([^"]+)"', html)
    table = episodes(root=state_ds)
    assert len(videos) == int(table["success"].any()) + int((~table["success"].astype(bool)).any())
    assert {base64.b64decode(v) for v in videos} == {p.read_bytes() for p in (out / "videos").glob("*.mp4")}
    failed = episodes(root=state_ds).query("~success")
    for cause in set(failed["cause"]):  # the failure causes table names every cause, or says there was none
        assert str(cause) in html
    if failed.empty:
        assert "no failed episodes" in html
    assert "complementary_info.object_z" in html or "does not store the object height" in html


def test_visualize_default_out_dir(state_ds: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    assert visualize.main([STATE_REPO, "--root", str(state_ds), "--no-videos"]) == 0
    expected = Path("outputs") / STATE_REPO / "report" / "report.html"
    assert capsys.readouterr().out.strip() == str(expected)
    assert (tmp_path / expected).is_file()
    assert not (state_ds / "report").exists(), "the report must not be written into the dataset"


def test_visualize_camera_strip_when_images_stored(image_ds: Path, tmp_path: Path) -> None:
    out = tmp_path / "report"
    assert visualize.main([IMAGE_REPO, "--root", str(image_ds), "--out", str(out), "--episode", "1",
                           "--no-videos"]) == 0
    images = _check_report(out / "report.html", expect_camera=True)
    strip = images["camera_episode_1.png"]
    assert strip.width > 1000
    frames = visualize.camera_frames(IMAGE_REPO, image_ds, 1)
    length = int(episodes(root=image_ds)["length"][1])
    assert 1 < length <= IMAGE_STEPS
    assert [i for i, _ in frames] == sorted({int(i) for i in np.linspace(0, length - 1, 8).round()})
    assert all(f.shape == (480, 640, 3) and f.dtype == np.uint8 and f.std() > 10 for _, f in frames)


@pytest.mark.parametrize("args, message", [
    (["--episode", "3"], "valid 0..2"),
    (["--episode", "-1"], "valid 0..2"),
])
def test_visualize_bad_episode_exits_2(state_ds: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                       args: list[str], message: str) -> None:
    assert visualize.main([STATE_REPO, "--root", str(state_ds), "--out", str(tmp_path / "r"), *args]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert message in _one_error_line(captured.err)
    assert not (tmp_path / "r" / "report.html").exists()


def test_visualize_bad_root_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert visualize.main(["local/x", "--root", str(tmp_path / "missing"), "--out", str(tmp_path / "r")]) == 2
    _one_error_line(capsys.readouterr().err)


# --- LeRobot's stock viewer ------------------------------------------------------------------------------------


def _torchcodec_works() -> bool:
    try:
        importlib.import_module("torchcodec.decoders")
        return True
    except Exception:  # noqa: BLE001 - any failure (missing FFmpeg libraries) means LeRobot's default decoder is broken
        return False


PYAV_SHIM = """
import sys
import lerobot.datasets.lerobot_dataset as m
m.get_safe_default_codec = lambda: "pyav"  # torchcodec is installed but cannot load FFmpeg here
from lerobot.scripts.lerobot_dataset_viz import main
sys.argv = ["lerobot-dataset-viz", *sys.argv[1:]]
main()
"""


def _stock_viz(repo: str, root: Path, out: Path, cmd: list[str], extra: tuple[str, ...] = ()) -> Path:
    args = ["--repo-id", repo, "--root", str(root), "--episode-index", "0", "--save", "1", "--output-dir", str(out),
            *extra]
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    proc = subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=300, env=env, cwd=out.parent)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rrd = out / f"{repo.replace('/', '_')}_episode_0.rrd"
    assert rrd.is_file() and rrd.stat().st_size > 10_000
    return rrd


def _console_script() -> list[str]:
    script = Path(sys.executable).parent / "lerobot-dataset-viz"
    return [str(script)] if script.is_file() else [sys.executable, "-m", "lerobot.scripts.lerobot_dataset_viz"]


def test_stock_lerobot_dataset_viz_state_dataset(state_ds: Path, tmp_path: Path) -> None:
    _stock_viz(STATE_REPO, state_ds, tmp_path / "rrd", _console_script())


def test_stock_lerobot_dataset_viz_image_dataset(image_ds: Path, tmp_path: Path) -> None:
    """The viewer decodes with LeRobot's default backend (torchcodec when installed); where torchcodec cannot load
    its FFmpeg libraries the same script is run with PyAV, which is what our datasets are written for."""
    cmd = _console_script() if _torchcodec_works() else [sys.executable, "-c", PYAV_SHIM]
    _stock_viz(IMAGE_REPO, image_ds, tmp_path / "rrd", cmd, ("--num-workers", "0"))
