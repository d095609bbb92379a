"""What a finished run leaves for people: evaluation, diagnosis, videos linked from the card, 12-D actions."""

from __future__ import annotations

import json
import os
from pathlib import Path

from gpayn_policies.checkpoint import from_pretrained
from gpayn_policies.train import main as train_main

from .conftest import TINY

os.environ.setdefault("HF_HUB_OFFLINE", "1")
SHORT = [*TINY[:TINY.index("--max-episode-steps") + 1], "40", *TINY[TINY.index("--max-episode-steps") + 2:]]
"""TINY with 40-step episodes: every frame of an evaluation video is rendered."""


def test_evaluate_cli(demos: Path, tmp_path: Path, capsys) -> None:
    from gpayn_policies.evaluate import main as evaluate_main

    out = tmp_path / "run"
    assert train_main(["--method", "sac", "--steps", "20", "--eval-every", "20", "--output", str(out), *TINY]) == 0
    assert evaluate_main([str(out), "--episodes", "2", "--out", str(tmp_path / "ev")]) == 0
    summary = json.loads((tmp_path / "ev" / "summary.json").read_text())
    assert summary["episodes"] == 2 and 0.0 <= summary["success_rate"] <= 1.0
    assert (tmp_path / "ev" / "episode_strip.png").is_file()
    assert evaluate_main([str(tmp_path / "nothing")]) == 2


def test_diagnose_reports_outcomes_drift_and_actions(demos: Path, tmp_path: Path, capsys) -> None:
    from gpayn_policies.diagnose import main as diagnose

    out = tmp_path / "run"
    assert train_main(["--method", "gpayn", "--dataset", "local/sugar", "--dataset-root", str(demos), "--steps", "20",
                       "--eval-every", "20", "--eval-episodes", "1", "--output", str(out), *TINY]) == 0
    report = tmp_path / "diag.json"
    assert diagnose([str(out / "checkpoints" / "last"), "--episodes", "1", "--dataset", str(demos),
                     "--json", str(report)]) == 0
    text = capsys.readouterr().out
    assert "arm still on" in text and "target moved" in text
    (row,) = json.loads(report.read_text()).values()
    assert row[0]["cause"] in {"ik_failure", "timeout", "moved_object", "fell", "success"}
    assert len(row[0]["mean_abs_action"]) == 15 and len(row[0]["drift_m"]) == 3
    assert diagnose([str(tmp_path)]) == 2  # not a checkpoint folder


def test_final_evaluation_videos_are_written_and_linked_from_the_card(demos: Path, tmp_path: Path) -> None:
    import av

    out = tmp_path / "run"
    assert train_main(["--method", "sac", "--steps", "20", "--eval-every", "20", "--eval-episodes", "2",
                       "--output", str(out), "--eval-videos", "final", *SHORT]) == 0
    ckpt = (out / "checkpoints" / "last").resolve()
    videos = sorted((ckpt / "videos").glob("*.mp4"))
    assert videos and all(v.name.startswith(("success_seed", "failure_seed")) for v in videos)
    card = (ckpt / "README.md").read_text()
    assert all(f"videos/{v.name}" in card for v in videos)
    with av.open(str(videos[0])) as c:
        assert sum(1 for _ in c.decode(c.streams.video[0])) > 1
    from gpayn_policies.evaluate import main as evaluate

    assert evaluate([str(ckpt), "--episodes", "2", "--no-strip", "--video", "--out", str(tmp_path / "ev")]) == 0
    assert sorted(p.name for p in (tmp_path / "ev" / "videos").glob("*.mp4"))


def test_without_rotation_the_policy_has_a_12_d_action_and_the_demos_fit(demos: Path, tmp_path: Path) -> None:
    out = tmp_path / "norot"
    assert train_main(["--method", "gpayn", "--dataset", "local/sugar", "--dataset-root", str(demos), "--steps", "20",
                       "--eval-every", "20", "--eval-episodes", "1", "--output", str(out), "--no-rotation",
                       "--eval-videos", "final", *SHORT]) == 0
    agent, config = from_pretrained(out / "checkpoints" / "last")
    assert config["action_dim"] == 12
    assert json.loads((out / "train_config.json").read_text())["rotation"] is False
    assert list((out / "checkpoints" / "last" / "videos").glob("*.mp4"))  # replayed with the 12-D actions

