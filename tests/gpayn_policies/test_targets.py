"""The learning issue's targets are decided from results.json as built by ``results.build_results``: each one flips
between met and missed when the runs move across its bar, and the CLI refuses a grid it cannot judge."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from gpayn_policies import targets
from gpayn_policies.results import build_results

STEPS = [10_000, 20_000, 30_000, 40_000]


def _history(success: list[float], length: float = 90.0) -> list[dict]:
    return [{"step": s, "success_rate": r, "mean_steps_to_success": length if r else float("nan")}
            for s, r in zip(STEPS, success, strict=True)]


def _pair(gpayn: list[list[float]], sac: list[list[float]], pipeline: list[int], length: float = 90.0) -> dict:
    histories = {"gpayn": {i: _history(c, length) for i, c in enumerate(gpayn)},
                 "sac": {i: _history(c) for i, c in enumerate(sac)}}
    return build_results(histories, 0.8, 600.0, "cpu", pipeline={"states": pipeline})


def _grid(**kw) -> dict:
    good = [[0.6, 0.9, 0.9, 0.9], [0.7, 0.85, 0.9, 0.95], [0.5, 0.9, 0.95, 0.9]]
    bad = [[0.0, 0.1, 0.2, 0.1], [0.0, 0.2, 0.1, 0.2], [0.1, 0.0, 0.1, 0.2]]
    return {k: _pair(kw.get("gpayn", good), bad, kw.get("pipeline", [1] * 8 + [0] * 2), kw.get("length", 90.0))
            for k in targets.HIGHLIGHTED}


def _met(grid: dict) -> list[bool]:
    return [t.met for t in targets.check(grid)]


def test_all_met_when_above_the_pipeline_stable_and_short():
    assert _met(_grid()) == [True] * 7


def test_each_target_flips_on_its_own():
    assert _met(_grid(pipeline=[1] * 10))[:4] == [False] * 4  # 0.91 < 1.00 on every pair, pooled too
    dropped = [[0.6, 0.95, 0.9, 0.6], [0.7, 0.85, 0.9, 0.95], [0.5, 0.9, 0.95, 0.9]]  # seed 0 loses 0.35
    assert _met(_grid(gpayn=dropped))[4] is False
    assert _met(_grid(length=200.0))[6] is False
    level = [[0.1, 0.2, 0.1, 0.2], [0.0, 0.1, 0.2, 0.1], [0.1, 0.1, 0.0, 0.2]]  # level with SAC
    assert _met(_grid(gpayn=level))[5] is False


def test_cli_writes_the_table_and_refuses_a_pair_without_pipeline(tmp_path):
    for key, r in _grid().items():
        (tmp_path / key).mkdir()
        (tmp_path / key / "results.json").write_text(json.dumps(r))
    run = subprocess.run([sys.executable, "-m", "gpayn_policies.targets", str(tmp_path)], capture_output=True,
                         text=True)
    assert run.returncode == 0, run.stderr
    assert "7 of 7 targets met" in run.stdout and (tmp_path / "targets.md").is_file()
    r = json.loads((tmp_path / targets.HIGHLIGHTED[0] / "results.json").read_text())
    r.pop("pipeline")
    (tmp_path / targets.HIGHLIGHTED[0] / "results.json").write_text(json.dumps(r))
    run = subprocess.run([sys.executable, "-m", "gpayn_policies.targets", str(tmp_path)], capture_output=True,
                         text=True)
    assert run.returncode == 2 and run.stderr.count("\n") == 1 and "no demo pipeline" in run.stderr


@pytest.mark.parametrize("missing", ["nowhere"])
def test_missing_grid_is_one_line(tmp_path, missing):
    run = subprocess.run([sys.executable, "-m", "gpayn_policies.targets", str(tmp_path / missing)],
                         capture_output=True, text=True)
    assert run.returncode == 2 and "not found" in run.stderr and "Traceback" not in run.stderr
