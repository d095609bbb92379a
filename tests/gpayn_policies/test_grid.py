"""The experiment grid on a real local Dask cluster: two pairs, a failing run reported while the others finish.
(Resuming after a killed driver: ``test_grid_cluster.py``.)"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from gpayn_policies.experiment import _pairs
from gpayn_policies.grid import evaluated_step, finished, train_task

os.environ.setdefault("HF_HUB_OFFLINE", "1")


def _grid(out: Path, data: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "gpayn_policies.experiment", "--object", "004_sugar_box", "--generator",
           "superquadric,vgn", "--methods", "sac", "--variant", "broken=sac:batch_size=0", "--seeds", "0",
           "--budget", "cpu", "--steps", "20", "--eval-every", "20", "--eval-episodes", "1",
           "--max-episode-steps", "100", "--demo-episodes", "1", "--parallel", "2", "--out", str(out)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=data)


@pytest.fixture(scope="module")
def grid(tmp_path_factory) -> tuple[Path, Path, subprocess.CompletedProcess]:
    work = tmp_path_factory.mktemp("grid")
    (work / "datasets").mkdir()  # the demo datasets go to ./datasets/local/<pair>, here under tmp
    out = work / "out"
    return work, out, _grid(out, work)


def test_a_grid_runs_every_pair_and_reports_the_failed_run(grid) -> None:
    work, out, proc = grid
    assert proc.returncode == 1, proc.stderr[-3000:]  # one variant cannot run: reported, not fatal
    assert "failed: 004_sugar_box__vgn/broken/seed0" in proc.stderr and "batch_size must be > 0" in proc.stderr
    results = json.loads((out / "results.json").read_text())
    assert set(results) == {"004_sugar_box__superquadric", "004_sugar_box__vgn"}
    for pair, r in results.items():
        assert r["methods"]["sac"]["seeds"]["0"]["steps"] == [20]
        assert 0.0 <= r["demo_success"] <= 1.0
        assert len(r["pipeline"]["states"]) == 1 and r["pipeline"]["generator"] == pair.split("__")[1]  # a task too
        assert finished(out / pair / "runs" / "sac" / "seed0", 20)
        assert (out / pair / "comparison.png").is_file() and (out / pair / "results.md").is_file()
    for name in ("grid.png", "grid.md", "grid.html"):
        assert (out / name).stat().st_size > 0
    assert "| 004_sugar_box__vgn | sac | 1 |" in (out / "grid.md").read_text()
    assert "runs finished" in proc.stdout  # progress lines


def test_a_finished_run_is_not_trained_again_and_reports_no_steps(tmp_path: Path) -> None:
    run = tmp_path / "seed0"
    assert evaluated_step(run) == 0 and not finished(run, 20)
    run.mkdir()
    (run / "metrics.jsonl").write_text(json.dumps({"step": 10}) + "\n" + json.dumps({"step": 20}) + "\n")
    assert evaluated_step(run) == 20 and finished(run, 20) and not finished(run, 30)
    # the driver's ETA scales seconds by steps trained: a run found finished contributes nothing
    assert train_task({"steps": 20}, str(run)) == {"run": str(run), "seconds": 0.0, "steps": 0}
    assert not (run / "train.log").exists()


def test_pairs_all_and_unknown() -> None:
    assert len(_pairs("all", "all")) == 10
    assert _pairs("004_sugar_box", "all") == [("004_sugar_box", "superquadric"), ("004_sugar_box", "vgn")]
    from envs.errors import GpaynError

    with pytest.raises(GpaynError, match="no experiment config for 999_box__vgn"):
        _pairs("999_box", "vgn")


def test_report_only_rewrites_the_reports_without_training(grid, monkeypatch) -> None:
    from gpayn_policies.experiment import main

    work, out, _ = grid
    monkeypatch.chdir(work)
    (out / "results.json").unlink()
    before = {p: p.stat().st_mtime for p in out.glob("*/runs/*/seed0/metrics.jsonl")}
    code = main(["--object", "004_sugar_box", "--generator", "superquadric,vgn", "--methods", "sac", "--seeds", "0",
                 "--budget", "cpu", "--steps", "20", "--report-only", "--out", str(out)])
    assert code == 0
    assert set(json.loads((out / "results.json").read_text())) == {"004_sugar_box__superquadric",
                                                                    "004_sugar_box__vgn"}
    assert before == {p: p.stat().st_mtime for p in out.glob("*/runs/*/seed0/metrics.jsonl")}


def test_report_only_from_a_committed_pair_folder_alone(grid, monkeypatch, tmp_path) -> None:
    """A committed pair folder keeps metrics CSVs and cards, not run folders: its report rebuilds from them."""
    import shutil

    from gpayn_policies.experiment import main

    work, out, _ = grid
    pair = "004_sugar_box__superquadric"
    kept = tmp_path / pair
    shutil.copytree(out / pair, kept, ignore=shutil.ignore_patterns("runs"))
    original = json.loads((out / pair / "results.json").read_text())["methods"]["sac"]
    (kept / "results.json").unlink()
    monkeypatch.chdir(work)
    code = main(["--object", "004_sugar_box", "--generator", "superquadric", "--methods", "sac", "--seeds", "0",
                 "--budget", "cpu", "--steps", "20", "--report-only", "--out", str(kept)])
    assert code == 0 and not (kept / "runs").exists()
    rebuilt = json.loads((kept / "results.json").read_text())
    assert rebuilt["methods"]["sac"]["seeds"] == original["seeds"]
    assert rebuilt["software"] == json.loads((out / pair / "results.json").read_text())["software"]
