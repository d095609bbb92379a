"""results.json across seeds, its statistics and the multi-seed experiment command end to end."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import mujoco
import pytest

from gpayn_policies.results import build_results, pooled_comparison, pooled_table, results_table, t_interval


def _history(success: list[float], lengths: list[float]) -> list[dict]:
    return [{"step": 10 * (i + 1), "success_rate": s, "mean_steps_to_success": n}
            for i, (s, n) in enumerate(zip(success, lengths, strict=True))]


def test_results_json_has_the_schema_and_the_statistics_across_seeds() -> None:
    nan = float("nan")
    histories = {"gpayn": {0: _history([0.2, 0.6, 0.8, 0.9], [300, 200, 150, 100]),
                           1: _history([0.0, 0.4, 0.6, 0.7], [nan, 250, 200, 180])},
                 "sac": {0: _history([0.0, 0.0, 0.0, 0.0], [nan] * 4)}}
    r = build_results(histories, demo_success=0.7, demo_mean_length=610.0, budget="cpu")
    assert set(r) >= {"demo_success", "methods"} and r["demo_success"] == 0.7
    seed1 = r["methods"]["gpayn"]["seeds"]["1"]
    assert seed1 == {"steps": [10, 20, 30, 40], "success": [0.0, 0.4, 0.6, 0.7],
                     "mean_length_success": [None, 250.0, 200.0, 180.0]}
    s = r["methods"]["gpayn"]["summary"]
    assert s["final_success_mean"] == pytest.approx(0.8)
    assert s["last3_success_mean"] == pytest.approx((0.6 + 0.8 + 0.9 + 0.4 + 0.6 + 0.7) / 6)
    assert s["steps_to_demo_success"] == [30, 40]
    lo, hi = t_interval([0.9, 0.7])  # half width = t(0.975, 1 dof) * sd / sqrt(n)
    assert lo < 0.8 < hi and hi - lo == pytest.approx(2 * 12.706 * math.sqrt(0.02) / math.sqrt(2), rel=1e-3)
    assert s["final_success_ci95"] == (0.0, 1.0)  # a success rate's interval is clipped to [0, 1]
    assert r["methods"]["sac"]["summary"]["steps_to_demo_success"] == [None]
    json.dumps(r, allow_nan=False)  # strict JSON: no NaN anywhere
    table = results_table(r)
    assert "| gpayn | 2 | 0.80 [" in table and "| sac | 1 | 0.00 |" in table and "never" in table


def test_t_interval_of_one_value_is_the_value() -> None:
    assert t_interval([0.5]) == (0.5, 0.5)


def _pair(curves: dict[str, list[list[float]]]) -> dict:
    """One pair's results from each method's success curves (one per seed)."""
    h = {m: {i: _history(c, [100.0] * len(c)) for i, c in enumerate(cs)} for m, cs in curves.items()}
    return build_results(h, demo_success=0.8, demo_mean_length=610.0, budget="cpu")


def test_pooled_comparison_pools_runs_over_pairs_and_gives_welch_difference() -> None:
    # last-3 means per run: gpayn 0.5, 0.7 (pair a) and 0.9 (pair b); sac 0.1, 0.3 and 0.5
    grid = {"a__x": _pair({"gpayn": [[0.0, 0.5, 0.5, 0.5], [0.7, 0.7, 0.7]],
                           "sac": [[0.1, 0.1, 0.1], [0.3, 0.3, 0.3]]}),
            "b__x": _pair({"gpayn": [[0.9, 0.9, 0.9]], "sac": [[0.9, 0.5, 0.5, 0.5]]})}
    p = pooled_comparison(grid)
    assert p["gpayn"]["runs"] == 3 and p["gpayn"]["pairs"] == 2 and "reference" not in p["gpayn"]
    assert p["gpayn"]["last3_mean"] == pytest.approx(0.7) and p["sac"]["last3_mean"] == pytest.approx(0.3)
    s = p["sac"]
    assert s["reference"] == "gpayn" and s["difference"] == pytest.approx(0.4)
    # Welch with equal sds 0.2, n = 3 each: t = 2.449 on 4 dof, half width t(0.975, 4) * 0.1633
    assert s["welch_p"] == pytest.approx(0.0704, abs=1e-3)
    assert s["difference_ci95"] == pytest.approx((0.4 - 0.4534, 0.4 + 0.4534), abs=1e-3)
    assert s["pairs_above"] == 2 and s["pairs_shared"] == 2
    table = pooled_table(p)
    assert "| gpayn | 3 | 2 | 0.70 [" in table and "gpayn - sac: +0.40" in table and "2 of 2" in table
    assert pooled_comparison({}) == {}


def test_pooled_difference_uses_only_the_pairs_both_methods_ran() -> None:
    # oerld ran on pair b only: its difference is against gpayn's runs there (0.9, 0.7), not gpayn's whole grid
    grid = {"a__x": _pair({"gpayn": [[0.1] * 3, [0.3] * 3]}),
            "b__x": _pair({"gpayn": [[0.9] * 3, [0.7] * 3], "oerld": [[0.5] * 3, [0.3] * 3]})}
    o = pooled_comparison(grid)["oerld"]
    assert o["runs"] == 2 and o["pairs"] == 1 and o["pairs_shared"] == 1 and o["pairs_above"] == 1
    assert o["difference"] == pytest.approx(0.4)  # 0.8 - 0.4; against the whole grid it would be 0.1
    assert "p = " in pooled_table(pooled_comparison(grid))


@pytest.mark.slow
def test_multi_seed_experiment_writes_results_for_every_seed(tmp_path: Path, monkeypatch, capsys) -> None:
    from gpayn_policies.experiment import main

    monkeypatch.chdir(tmp_path)
    out = tmp_path / "exp"
    methods = ["gpayn"] if os.environ.get("GPAYN_REDUCED") == "1" else ["gpayn", "sac"]  # CI: 2 runs, not 4
    argv = ["--methods", ",".join(methods), "--seeds", "0,1", "--steps", "40", "--eval-every", "20",
            "--eval-episodes", "1", "--max-episode-steps", "100", "--demo-episodes", "1", "--out", str(out)]
    assert main(argv) == 0
    r = json.loads((out / "results.json").read_text())
    assert set(r["methods"]) == set(methods)
    for m in methods:
        assert set(r["methods"][m]["seeds"]) == {"0", "1"}
        assert r["methods"][m]["seeds"]["1"]["steps"] == [20, 40]
    for f in ("comparison.png", "results.md", "results.html", "metrics/gpayn__seed1.csv", "cards/gpayn__seed0.md"):
        assert (out / f).is_file(), f
    (software,) = r["software"]  # every run of this process used the same versions: one set, named in results.md
    assert software["mujoco"] == mujoco.__version__
    assert f"software: python {software['python']}, cpu {software['cpu']}, gpayn " in (out / "results.md").read_text()
    # the demo pipeline ran once on the evaluation's states (1 episode per evaluation: 1 state), beside the runs
    pipeline = r["pipeline"]
    assert len(pipeline["states"]) == 1 and pipeline["seed_base"] == 1_000_000
    assert pipeline["software"]["mujoco"] == software["mujoco"]  # (a commit landing mid-test changes "gpayn")
    assert r["methods"]["gpayn"]["summary"]["vs_pipeline"]["seeds"] == 2
    assert "## Against the demo pipeline on the evaluation states" in (out / "results.md").read_text()
    # the same command again skips the finished runs and reuses the pipeline's outcomes
    capsys.readouterr()
    assert main(argv) == 0
    again = json.loads((out / "results.json").read_text())
    assert again["methods"]["gpayn"]["seeds"]["0"]["steps"] == [20, 40] and again["pipeline"] == pipeline
    out_text = capsys.readouterr().out
    assert "demo pipeline on the evaluation states" in out_text and "(stored)" in out_text  # not run again
