"""``grid_merge``: one grid report from pair folders written in different sittings, and its refusals."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gpayn_policies.grid_merge import main
from gpayn_policies.results import build_results


def _pair(folder: Path, success: dict[str, list[float]], budget: str = "cpu", demo: float = 0.7,
          pipeline: list[int] | None = None) -> Path:
    histories = {m: {s: [{"step": 10 * (i + 1), "success_rate": v, "mean_steps_to_success": 100.0 if v else None}
                         for i, v in enumerate(curve)] for s in (0, 1)} for m, curve in success.items()}
    folder.mkdir(parents=True)
    p = None if pipeline is None else {"object": "o", "generator": "g", "seed_base": 1_000_000, "states": pipeline,
                                       "causes": ["success" if x else "ik_failure" for x in pipeline],
                                       "software": {"mujoco": "4.2.0"}}
    (folder / "results.json").write_text(json.dumps(build_results(histories, demo, 610.0, budget, pipeline=p)))
    return folder


def test_merges_pairs_into_one_grid_and_never_overwrites(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    a = _pair(tmp_path / "004_sugar_box__superquadric__cpu_budget2", {"gpayn": [0.2, 0.6], "sac": [0.0, 0.1]})
    b = _pair(tmp_path / "anything", {"gpayn": [0.5, 0.9], "sac": [0.0, 0.0], "awac": [0.3, 0.3]}, demo=0.78)
    out = tmp_path / "grid"
    assert main([str(a), f"021_bleach_cleanser__superquadric={b}", "--out", str(out), "--methods", "gpayn,sac"]) == 0
    grid = json.loads((out / "results.json").read_text())
    assert list(grid) == ["004_sugar_box__superquadric", "021_bleach_cleanser__superquadric"]
    bleach = grid["021_bleach_cleanser__superquadric"]
    assert list(bleach["methods"]) == ["gpayn", "sac"] and bleach["demo_success"] == 0.78  # awac left out
    assert bleach["methods"]["gpayn"]["seeds"]["1"]["success"] == [0.5, 0.9]
    md = (out / "grid.md").read_text()
    assert "| 021_bleach_cleanser__superquadric | gpayn | 2 | 0.90 [0.90, 0.90] | 0.70 [0.70, 0.70] |" in md
    assert "## Pooled over the grid's runs" in md and "| sac | 4 | 2 | 0.03 [" in md and "2 of 2" in md
    assert "Pooled over the grid's runs</h2>" in (out / "grid.html").read_text()
    assert "2 of 10 pairs" in md and "035_power_drill__vgn" in md  # the pairs still missing are named
    assert (out / "grid.png").stat().st_size > 10_000 and "<img src='data:image/png;base64," in \
        (out / "grid.html").read_text()
    assert str(b) in (out / "sources.md").read_text()
    before = (out / "results.json").read_text()
    capsys.readouterr()
    assert main([str(a), "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err and (out / "results.json").read_text() == before
    assert main([str(a), "--out", str(out), "--force"]) == 0
    assert list(json.loads((out / "results.json").read_text())) == ["004_sugar_box__superquadric"]


def test_refuses_inputs_that_cannot_make_one_grid(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    cpu = _pair(tmp_path / "004_sugar_box__vgn", {"gpayn": [0.1]})
    paper = _pair(tmp_path / "006_mustard_bottle__vgn", {"gpayn": [0.1]}, budget="paper")
    out = str(tmp_path / "grid")
    cases = {"different budgets": [str(cpu), str(paper)],
             "must start with <object>__<generator>": [str(_pair(tmp_path / "sugar", {"gpayn": [0.1]}))],
             "no results for sac": [str(cpu), "--methods", "gpayn,sac"],
             "given twice": [str(cpu), f"004_sugar_box__vgn={cpu}"],
             "no such file": [str(tmp_path / "004_sugar_box__superquadric")]}
    for message, args in cases.items():
        capsys.readouterr()
        assert main([*args, "--out", out]) == 2, message
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not Path(out).exists()


def test_carries_each_pairs_pipeline_and_pools_method_minus_pipeline(tmp_path: Path) -> None:
    a = _pair(tmp_path / "004_sugar_box__superquadric", {"gpayn": [0.2, 0.6], "sac": [0.0, 0.1]}, pipeline=[1, 1, 0, 1])
    b = _pair(tmp_path / "021_bleach_cleanser__superquadric", {"gpayn": [0.5, 0.9]}, pipeline=[1, 0])
    c = _pair(tmp_path / "004_sugar_box__vgn", {"gpayn": [0.5, 0.5]})  # no pipeline run on its states yet
    out = tmp_path / "grid"
    assert main([str(a), str(b), str(c), "--out", str(out), "--methods", "gpayn"]) == 0
    grid = json.loads((out / "results.json").read_text())
    assert grid["004_sugar_box__superquadric"]["pipeline"]["states"] == [1, 1, 0, 1]
    assert "pipeline" not in grid["004_sugar_box__vgn"]
    md = (out / "grid.md").read_text()
    assert "## Against the demo pipeline on the evaluation states" in md and "2 of 3 pairs have it" in md
    # last-3 means (both seeds alike): 0.4 - 0.75 on the sugar box, 0.7 - 0.5 on the bleach cleanser
    assert "| 004_sugar_box__superquadric | gpayn | 2 | 0.40 | 0.75 | -0.35 [-0.35, -0.35] | 0 of 2 seeds |" in md
    assert "| **pooled, 2 pairs** | gpayn | 4 | 0.55 | 0.62 | -0.08 [" in md and "| 1 of 2 pairs |" in md
    assert "sac" not in md.split("## Against the demo pipeline")[1]  # --methods applies to it too
    assert "Against the demo pipeline on the evaluation states</h2>" in (out / "grid.html").read_text()
    sources = (out / "sources.md").read_text()
    assert "| 3/4, mujoco 4.2.0 |" in sources and "pipeline_eval" in sources
