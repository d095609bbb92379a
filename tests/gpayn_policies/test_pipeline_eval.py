"""The demo pipeline on the evaluation's states: the states themselves, the per-state outcomes and their reuse, the
paired differences in the pair and grid reports, and the command's refusals."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from gpayn_policies import pipeline_eval
from gpayn_policies.evaluation import EVAL_SEED_BASE
from gpayn_policies.pipeline_eval import is_cached, main, pipeline_env, pipeline_key, run_pipeline, state_seeds
from gpayn_policies.results import build_results, pipeline_grid_section, pipeline_section, with_pipeline

OBJ, GEN = "004_sugar_box", "true_pose"  # the cheapest resets; the pipeline code is the same for every generator


def _history(success: list[float]) -> list[dict]:
    return [{"step": 10 * (i + 1), "success_rate": s, "mean_steps_to_success": 100.0} for i, s in enumerate(success)]


def _pipeline(states: list[int], obj: str = OBJ, gen: str = GEN) -> dict:
    return {"object": obj, "generator": gen, "seed_base": EVAL_SEED_BASE, "episodes": len(states), "states": states,
            "causes": ["success" if s else "ik_failure" for s in states], "software": {"mujoco": "4.2.0"}}


def test_the_pipeline_starts_from_the_evaluation_envs_states_and_records_each_outcome_in_order() -> None:
    from gpayn_policies.train_config import TrainConfig
    from gpayn_policies.trainer import make_envs

    key = pipeline_key(OBJ, GEN, 2)
    assert list(state_seeds(key)) == [EVAL_SEED_BASE, EVAL_SEED_BASE + 1]
    # the evaluation's own envs (fast resets, its episode cap) against the pipeline's, seed by seed
    cfg = TrainConfig(method="sac", object=OBJ, generator=GEN, obs="state", max_episode_steps=100, device="cpu")
    envs, env = make_envs(cfg, 1, processes=False, autoreset=False), pipeline_env(key)
    try:
        for k, seed in enumerate(state_seeds(key)):
            raw, _ = envs.reset(seed=[EVAL_SEED_BASE + k])
            obs, _ = env.reset(seed=seed)
            for name in ("joints", "cartesian", "object_center"):
                np.testing.assert_array_equal(raw[name][0], obs[name], err_msg=name)
    finally:
        envs.close()
        env.close()
    p = run_pipeline(key, progress=False)
    assert {k: p[k] for k in key if k != "software"} == {k: v for k, v in key.items() if k != "software"}
    assert len(p["states"]) == len(p["causes"]) == len(p["lengths"]) == 2 and set(p["states"]) <= {0, 1}
    assert [c == "success" for c in p["causes"]] == [bool(s) for s in p["states"]]
    assert p["success"] == sum(p["states"]) / 2 and all(n > 50 for n in p["lengths"])  # whole demos, not capped
    assert is_cached(p, key)
    json.dumps(p, allow_nan=False)


def test_a_stored_entry_is_reused_only_for_the_same_states_and_software() -> None:
    key = pipeline_key(OBJ, GEN, 3)
    entry = {**key, "states": [1, 0, 1]}
    assert is_cached(entry, key) and not is_cached(None, key)
    assert not is_cached(entry, pipeline_key(OBJ, GEN, 4))  # more states
    assert not is_cached(entry, pipeline_key(OBJ, GEN, 3, seed_base=0))  # other states
    assert not is_cached(entry, pipeline_key(OBJ, "vgn", 3))
    assert not is_cached({**entry, "software": {**key["software"], "mujoco": "3.17.0"}}, key)
    assert not is_cached({**entry, "states": [1, 0]}, key)  # an interrupted entry


def test_method_minus_pipeline_per_seed_with_a_t_interval_and_pooled_over_pairs() -> None:
    # last-3 means: gpayn 0.5 and 0.7 (pair a), 0.9 and 0.7 (pair b); sac 0.2 on pair a only
    a = build_results({"gpayn": {0: _history([0.0, 0.5, 0.5, 0.5]), 1: _history([0.7] * 3)},
                       "sac": {0: _history([0.2] * 3)}}, 0.7, 610.0, "cpu", pipeline=_pipeline([1, 1, 0, 1]))
    d = a["methods"]["gpayn"]["summary"]["vs_pipeline"]
    assert d["pipeline_success"] == 0.75 and d["per_seed"] == pytest.approx([-0.25, -0.05])
    half = 12.706 * math.sqrt(0.02) / math.sqrt(2)  # t(0.975, 1 dof) * sd / sqrt(n)
    assert d["difference_mean"] == pytest.approx(-0.15)
    assert half > 1 and d["difference_ci95"] == (-1.0, 1.0)  # clipped to [-1, 1]
    assert d["seeds_above"] == 0 and d["seeds"] == 2
    assert a["methods"]["sac"]["summary"]["vs_pipeline"]["difference_ci95"] == pytest.approx((-0.55, -0.55))
    assert a["methods"]["gpayn"]["seeds"]["1"] == {"steps": [10, 20, 30], "success": [0.7] * 3,
                                                   "mean_length_success": [100.0] * 3}  # today's keys, unchanged
    json.dumps(a, allow_nan=False)
    heading, caption, table = pipeline_section(a)
    assert "3/4 (0.75) on seeds 1000000-1000003; failed states (index: cause): 2 ik_failure" in caption
    assert "software is not recorded" in caption  # these runs' cards predate the record
    assert "| gpayn | 2 | 0.60 | 0.75 | -0.15 [-1.00, +1.00] | 0 of 2 seeds |" in table
    assert "| sac | 1 | 0.20 | 0.75 | -0.55 | 0 of 1 seeds |" in table
    b = build_results({"gpayn": {0: _history([0.9] * 3), 1: _history([0.7] * 3)}}, 0.7, 610.0, "cpu")
    assert pipeline_section(b) is None and "vs_pipeline" not in b["methods"]["gpayn"]["summary"]
    b = with_pipeline(b, _pipeline([1, 0, 0, 0]))  # 0.25: both seeds above it
    assert b["methods"]["gpayn"]["summary"]["vs_pipeline"]["seeds_above"] == 2
    _, _, grid = pipeline_grid_section({"a__x": a, "b__x": b, "c__x": build_results({}, 0.7, 610.0, "cpu")})
    # pooled over the 4 gpayn runs: (-0.25 - 0.05 + 0.65 + 0.45) / 4; above the pipeline on 1 of the 2 pairs
    assert "| b__x | gpayn | 2 | 0.80 | 0.25 | +0.55 [" in grid
    assert "| **pooled, 2 pairs** | gpayn | 4 | 0.70 | 0.50 | +0.20 [" in grid and "| 1 of 2 pairs |" in grid
    assert "| **pooled, 2 pairs** | sac | 1 | 0.20 | 0.75 | -0.55 | 0 of 1 pairs |" in grid


def _pair_folder(tmp_path: Path, name: str) -> Path:
    from gpayn_policies.experiment import render_pair_report

    folder = tmp_path / name
    folder.mkdir()
    r = build_results({"gpayn": {0: _history([0.2, 0.4, 0.6])}}, 0.7, 610.0, "cpu")
    render_pair_report(folder, r, OBJ, GEN, "python -m gpayn_policies.experiment --the-runs", "seeds [0]; 2 demos")
    return folder


def test_the_command_stores_the_outcomes_in_a_pair_folder_and_reuses_them(tmp_path: Path, capsys, monkeypatch) -> None:
    folder = _pair_folder(tmp_path, f"{OBJ}__{GEN}__check")
    assert main(["--object", OBJ, "--generator", GEN, "--episodes", "1", "--out", str(folder)]) == 0
    r = json.loads((folder / "results.json").read_text())
    (state,) = r["pipeline"]["states"]
    assert r["methods"]["gpayn"]["summary"]["vs_pipeline"]["difference_mean"] == pytest.approx(0.4 - state)
    md = (folder / "results.md").read_text()
    assert "`python -m gpayn_policies.experiment --the-runs`" in md and "seeds [0]; 2 demos" in md  # kept
    assert "## Against the demo pipeline on the evaluation states" in md and f"| gpayn | 1 | 0.40 | {state:.2f} |" in md
    assert "Against the demo pipeline on the evaluation states</h2>" in (folder / "results.html").read_text()
    out = capsys.readouterr().out
    assert "state  0 (seed 1000000): " in out and f"{state}/1 ({state:.2f})" in out
    monkeypatch.setattr(pipeline_eval, "run_pipeline", lambda *a, **k: pytest.fail("recomputed a stored entry"))
    assert main(["--object", OBJ, "--generator", GEN, "--episodes", "1", "--out", str(folder)]) == 0
    assert "(stored)" in capsys.readouterr().out
    assert json.loads((folder / "results.json").read_text())["pipeline"] == r["pipeline"]


def test_the_command_refuses_bad_input_in_one_line(tmp_path: Path, capsys) -> None:
    other = _pair_folder(tmp_path, "004_sugar_box__vgn")
    cases = {"--episodes must be >= 1": ["--episodes", "0"],
             "unknown object": ["--object", "999_box"],
             "unknown grasp generator": ["--generator", "nope"],
             "no such file": ["--out", str(tmp_path / "missing")],
             "not 004_sugar_box / superquadric": ["--generator", "superquadric", "--out", str(other)]}
    for message, args in cases.items():
        argv = ["--object", OBJ, "--generator", GEN, "--episodes", "1", *args]
        capsys.readouterr()
        assert main(argv) == 2, message
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "pipeline" not in json.loads((other / "results.json").read_text())
