"""Experiment results across seeds: the machine-readable ``results.json``, the summary table and its statistics.

``results.json`` (one object x generator pair)::

    {"demo_success": 0.8, "demo_mean_length": 610.0, "budget": "cpu",
     "software": [{"python": "3.11.7", "cpu": "...", "mujoco": "4.2.0", ...}], "software_unrecorded": 0,
     "methods": {"gpayn": {"seeds": {"0": {"steps": [...], "success": [...], "mean_length_success": [...]}},
                           "summary": {..., "vs_pipeline": {...}}}},
     "pipeline": {"states": [1, 0, ...], "causes": [...], "lengths": [...], "success": 0.7, "object": "...",
                  "generator": "...", "seed_base": 1000000, "episodes": 20, "software": {...}, ...}}

``mean_length_success`` is null at evaluations where no episode succeeded. Per method the summary gives the final
success (mean and 95 % Student-t interval across seeds), the mean of each seed's last ``LAST_K`` evaluations, the
best success, the env steps at which each seed first reached the demo pipeline's success, and the mean length of
successful evaluation grasps over the last evaluations. ``software`` lists the distinct version sets the runs were
trained with (``gpayn_policies.provenance``); ``software_unrecorded`` counts runs whose cards predate that record.

``pipeline`` (``gpayn_policies.pipeline_eval``) is the scripted demo pipeline run once on the evaluation's own states,
one 0/1 outcome per state in the evaluation's order; with it each summary gets ``vs_pipeline``: the method minus the
pipeline on those same states (``pipeline_difference``).
"""

from __future__ import annotations

import math

import numpy as np

from gpayn_policies.provenance import distinct

LAST_K = 3
"""Evaluations averaged for "final" performance (a single evaluation is noisy)."""


def t_interval(values: list[float], confidence: float = 0.95) -> tuple[float, float]:
    """Student-t interval of the mean across seeds; the point itself for one seed."""
    x = np.asarray(values, dtype=float)
    if len(x) < 2:
        m = float(x.mean()) if len(x) else float("nan")
        return m, m
    from scipy import stats

    half = stats.t.ppf(0.5 + confidence / 2, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x))
    return float(x.mean() - half), float(x.mean() + half)


def _finite(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def seed_curve(history: list[dict]) -> dict:
    """One run's evaluations: steps, success rates and mean lengths of successful episodes (null where none)."""
    return {"steps": [int(h["step"]) for h in history], "success": [float(h["success_rate"]) for h in history],
            "mean_length_success": [_finite(h.get("mean_steps_to_success")) for h in history]}


def steps_to_reach(curve: dict, target: float) -> int | None:
    for step, success in zip(curve["steps"], curve["success"], strict=True):
        if success >= target:
            return step
    return None


def _rate_interval(values: list[float]) -> tuple[float, float]:
    """``t_interval`` clipped to [0, 1]: a success rate's mean cannot leave it."""
    lo, hi = t_interval(values)
    return max(0.0, lo), min(1.0, hi)


def last_k_mean(curve: dict) -> float:
    """One run's mean success over its last ``LAST_K`` evaluations."""
    return float(np.mean(curve["success"][-LAST_K:]))


def method_summary(seeds: dict[str, dict], demo_success: float) -> dict:
    curves = [c for c in seeds.values() if c["steps"]]
    if not curves:
        return {"seeds": 0}
    final = [c["success"][-1] for c in curves]
    last_k = [last_k_mean(c) for c in curves]
    lengths = [v for c in curves for v in c["mean_length_success"][-LAST_K:] if v is not None]
    reach = [steps_to_reach(c, demo_success) for c in curves]
    return {
        "seeds": len(curves), "env_steps": max(c["steps"][-1] for c in curves),
        "final_success_mean": float(np.mean(final)), "final_success_ci95": _rate_interval(final),
        f"last{LAST_K}_success_mean": float(np.mean(last_k)), f"last{LAST_K}_success_ci95": _rate_interval(last_k),
        "best_success_mean": float(np.mean([max(c["success"]) for c in curves])),
        "steps_to_demo_success": reach,
        "mean_length_success_last": float(np.mean(lengths)) if lengths else None,
    }


def build_results(histories: dict[str, dict[int, list[dict]]], demo_success: float, demo_mean_length: float,
                  budget: str, software: list[dict[str, str] | None] | None = None,
                  pipeline: dict | None = None) -> dict:
    """``results.json`` content from {method: {seed: metrics history}}; ``software``: the version sets the
    runs were trained with (``gpayn_policies.provenance``): one entry per run, None where its card has no record;
    ``pipeline``: the demo pipeline on the evaluation states (``with_pipeline``)."""
    methods = {}
    for method, per_seed in histories.items():
        seeds = {str(s): seed_curve(h) for s, h in sorted(per_seed.items())}
        methods[method] = {"seeds": seeds, "summary": method_summary(seeds, demo_success)}
    results = {"demo_success": demo_success, "demo_mean_length": _finite(demo_mean_length), "budget": budget,
               "software": distinct(software or []), "software_unrecorded": sum(e is None for e in software or []),
               "methods": methods}
    return with_pipeline(results, pipeline)


def pipeline_difference(seeds: dict[str, dict], pipeline: dict) -> dict | None:
    """Method minus the demo pipeline on the same evaluation states: each seed's mean over its last ``LAST_K``
    evaluations minus the pipeline's success on those states, with a Student-t interval across seeds (clipped to
    [-1, 1]). The metrics keep each evaluation's rate, not its per-state outcomes, so the pairing is by state set:
    the bar is the pipeline's score on the very states the runs were scored on, not on the dataset's demo seeds."""
    curves = [c for c in seeds.values() if c["success"]]
    if not curves:
        return None
    bar = float(np.mean(pipeline["states"]))
    diffs = [last_k_mean(c) - bar for c in curves]
    lo, hi = t_interval(diffs)
    return {"pipeline_success": bar, "difference_mean": float(np.mean(diffs)),
            "difference_ci95": (max(-1.0, lo), min(1.0, hi)), "per_seed": diffs,
            "seeds_above": int(sum(d > 0 for d in diffs)), "seeds": len(diffs)}


def with_pipeline(results: dict, pipeline: dict | None) -> dict:
    """``results`` with ``pipeline`` stored and each method's ``summary["vs_pipeline"]`` (re)computed from it;
    unchanged without one."""
    if pipeline is None:
        return results
    methods = {}
    for name, m in results["methods"].items():
        summary = {k: v for k, v in m["summary"].items() if k != "vs_pipeline"}
        diff = pipeline_difference(m["seeds"], pipeline)
        methods[name] = {**m, "summary": {**summary, "vs_pipeline": diff} if diff else summary}
    return {**results, "methods": methods, "pipeline": pipeline}


def format_ci(summary: dict, key: str) -> str:
    """``mean [lo, hi]`` of a summary entry; the mean alone for one seed."""
    lo, hi = summary[f"{key}_ci95"]
    return f"{summary[f'{key}_mean']:.2f} [{lo:.2f}, {hi:.2f}]" if summary["seeds"] > 1 else \
        f"{summary[f'{key}_mean']:.2f}"


def reach_and_length_cells(summary: dict) -> tuple[str, str]:
    """Table cells: the steps at which each seed reached the demo pipeline's success, the mean successful length."""
    reach = ", ".join("never" if r is None else str(r) for r in summary["steps_to_demo_success"])
    length = summary["mean_length_success_last"]
    return reach, "-" if length is None else f"{length:.0f}"


def results_table(results: dict) -> str:
    """Markdown table: one row per method (mean and 95 % interval across seeds) and the demo pipeline."""
    demo = results["demo_success"]
    budget = results["budget"]
    lines = [f"Budget: **{budget}**" + (" (reduced CPU settings, not the paper's)" if budget == "cpu" else ""), "",
             f"| method | seeds | final success | mean of last {LAST_K} evals | best success | steps to reach demo "
             f"success ({demo:.2f}), per seed | mean length of successful eval grasps (last {LAST_K}) | env steps |",
             "|---|---|---|---|---|---|---|---|"]
    for name, m in results["methods"].items():
        s = m["summary"]
        if not s["seeds"]:
            lines.append(f"| {name} | 0 | (no evaluation) | | | | | |")
            continue
        reach, length = reach_and_length_cells(s)
        lines.append(f"| {name} | {s['seeds']} | {format_ci(s, 'final_success')} | "
                     f"{format_ci(s, f'last{LAST_K}_success')} | {s['best_success_mean']:.2f} | {reach} | {length} | "
                     f"{s['env_steps']} |")
    dl = results.get("demo_mean_length")
    lines.append(f"| demo pipeline | | {demo:.2f} | | | | {'-' if dl is None else f'{dl:.0f}'} | |")
    return "\n".join(lines)


def pooled_comparison(grid: dict[str, dict]) -> dict[str, dict]:
    """Each method's last-``LAST_K`` means pooled over every run of the grid, and its difference from the first
    method's (Welch t): one seed-noisy pair cannot separate two methods, the grid can.

    Runs are pooled as if exchangeable across pairs (pairs weigh by their seed counts). The difference uses only the
    pairs both methods ran (a method run on the easiest pair alone is not compared with the reference's whole grid);
    ``pairs_above`` counts the shared pairs where the reference's mean is higher, a check that does not pool.
    """
    from scipy import stats

    runs: dict[str, dict[str, list[float]]] = {}  # method -> pair -> last-k mean of each seed
    for key, r in grid.items():
        for name, m in r["methods"].items():
            vals = [last_k_mean(c) for c in m["seeds"].values() if c["success"]]
            if vals:
                runs.setdefault(name, {})[key] = vals
    if not runs:
        return {}
    ref = next(iter(runs))
    out = {}
    for name, by_pair in runs.items():
        vals = [v for pair in by_pair.values() for v in pair]
        entry = {"runs": len(vals), "pairs": len(by_pair), f"last{LAST_K}_mean": float(np.mean(vals)),
                 f"last{LAST_K}_ci95": _rate_interval(vals)}
        shared = [k for k in runs[ref] if k in by_pair]
        ours = [v for k in shared for v in runs[ref][k]]
        theirs = [v for k in shared for v in by_pair[k]]
        if name != ref and len(ours) > 1 and len(theirs) > 1:
            t = stats.ttest_ind(ours, theirs, equal_var=False)
            ci = t.confidence_interval(0.95)
            entry.update(reference=ref, difference=float(np.mean(ours) - np.mean(theirs)),
                         difference_ci95=(float(ci.low), float(ci.high)), welch_p=float(t.pvalue),
                         pairs_above=int(sum(np.mean(runs[ref][k]) > np.mean(by_pair[k]) for k in shared)),
                         pairs_shared=len(shared))
        out[name] = entry
    return out


def _p_value(p: float) -> str:
    return "p < 0.001" if p < 0.001 else f"p = {p:.3f}"


def pooled_table(pooled: dict[str, dict]) -> str:
    """Markdown table of ``pooled_comparison``."""
    lines = [f"| method | runs | pairs | mean of last {LAST_K}, pooled (95 % CI) | difference from the reference "
             "on the pairs both ran (95 % CI, Welch p) | pairs where the reference is higher |",
             "|---|---|---|---|---|---|"]
    ref = next(iter(pooled), None)
    for name, e in pooled.items():
        lo, hi = e[f"last{LAST_K}_ci95"]
        diff, pairs = ("(reference)" if name == ref else ""), ""
        if "reference" in e:
            dlo, dhi = e["difference_ci95"]
            diff = (f"{e['reference']} - {name}: {e['difference']:+.2f} [{dlo:+.2f}, {dhi:+.2f}], "
                    f"{_p_value(e['welch_p'])}")
            pairs = f"{e['pairs_above']} of {e['pairs_shared']}"
        lines.append(f"| {name} | {e['runs']} | {e['pairs']} | {e[f'last{LAST_K}_mean']:.2f} [{lo:.2f}, {hi:.2f}] | "
                     f"{diff} | {pairs} |")
    return "\n".join(lines)


# --- the demo pipeline on the evaluation states ---------------------------------------------------------------------
def _signed(mean: float, ci: tuple[float, float], n: int) -> str:
    return f"{mean:+.2f} [{ci[0]:+.2f}, {ci[1]:+.2f}]" if n > 1 else f"{mean:+.2f}"


PIPELINE_COLUMNS = (f"| method | seeds | mean of last {LAST_K} | demo pipeline, same states | last {LAST_K} - pipeline "
                    "(95 % CI across seeds) | above the pipeline |")


def _pipeline_row(name: str, d: dict, unit: str = "seeds") -> str:
    """One ``PIPELINE_COLUMNS`` row of a ``pipeline_difference`` (the method's mean is the bar plus the difference)."""
    return (f"| {name} | {d['seeds']} | {d['pipeline_success'] + d['difference_mean']:.2f} | "
            f"{d['pipeline_success']:.2f} | "
            f"{_signed(d['difference_mean'], d['difference_ci95'], d['seeds'])} | {d['seeds_above']} of "
            f"{d[unit]} {unit} |")


def describe_pipeline(pipeline: dict) -> str:
    """``14/20 (0.70) on seeds 1000000-1000019; failed states (index: cause): 1 ik_failure, ...``."""
    n, k, lo = len(pipeline["states"]), sum(pipeline["states"]), pipeline["seed_base"]
    fails = ", ".join(f"{i} {c}" for i, (s, c) in enumerate(zip(pipeline["states"], pipeline["causes"], strict=True))
                      if not s)
    return f"{k}/{n} ({k / n:.2f}) on seeds {lo}-{lo + n - 1}; failed states (index: cause): {fails or 'none'}"


def _software_note(results: dict) -> str:
    """Whether the pipeline ran under the runs' simulator: a MuJoCo version can change a state's outcome."""
    from gpayn_policies.provenance import one_line

    sw = results["pipeline"].get("software", {})
    runs = {e.get("mujoco") for e in results.get("software") or []}
    if not runs:
        tail = "; the runs' software is not recorded, so the pairing assumes they ran under the same MuJoCo"
    elif sw.get("mujoco") not in runs:
        tail = f"; the runs used mujoco {', '.join(sorted(map(str, runs)))}: a state's outcome may differ"
    else:
        tail = ""
    return f"The pipeline ran under {one_line(sw)}{tail}."


def _pair_rows(results: dict, prefix: str = "") -> list[str]:
    """``PIPELINE_COLUMNS`` rows of one pair's methods (none without a pipeline entry)."""
    p = results.get("pipeline")
    diffs = {name: pipeline_difference(m["seeds"], p) for name, m in results["methods"].items()} if p else {}
    return [prefix + _pipeline_row(name, d) for name, d in diffs.items() if d]


def pipeline_section(results: dict) -> tuple[str, str, str] | None:
    """(heading, caption, markdown table) of one pair's methods against the pipeline on the evaluation states;
    None without a pipeline entry."""
    p = results.get("pipeline")
    if p is None:
        return None
    caption = (f"The demo pipeline on the evaluation's own states ({p['object']} / {p['generator']}): "
               f"{describe_pipeline(p)}. Each seed's mean of its last {LAST_K} evaluations minus the pipeline's "
               f"success on those states; the interval is across seeds. {_software_note(results)}")
    table = "\n".join([PIPELINE_COLUMNS, "|---|---|---|---|---|---|", *_pair_rows(results)])
    return "Against the demo pipeline on the evaluation states", caption, table


def pooled_pipeline(grid: dict[str, dict]) -> dict[str, dict]:
    """Per method, ``pipeline_difference`` pooled over every run of the pairs that have a pipeline entry (runs
    exchangeable across pairs, as ``pooled_comparison``), and in how many pairs the seeds' mean is above it."""
    diffs: dict[str, list[float]] = {}  # method -> per run: last-k mean minus its pair's pipeline success
    bars: dict[str, list[float]] = {}  # method -> per run: its pair's pipeline success
    above: dict[str, list[bool]] = {}  # method -> per pair: the seeds' mean is above the pipeline
    for r in grid.values():
        for name, m in r["methods"].items() if r.get("pipeline") else ():
            d = pipeline_difference(m["seeds"], r["pipeline"])
            if d:
                diffs.setdefault(name, []).extend(d["per_seed"])
                bars.setdefault(name, []).extend([d["pipeline_success"]] * d["seeds"])
                above.setdefault(name, []).append(d["difference_mean"] > 0)
    out = {}
    for name, x in diffs.items():
        lo, hi = t_interval(x)
        out[name] = {"runs": len(x), "pairs": len(above[name]), "pipeline_success": float(np.mean(bars[name])),
                     "difference_mean": float(np.mean(x)), "difference_ci95": (max(-1.0, lo), min(1.0, hi)),
                     "pairs_above": int(sum(above[name]))}
    return out


def pipeline_grid_section(grid: dict[str, dict]) -> tuple[str, str, str] | None:
    """The grid's table against the pipeline: one row per pair and method, then one pooled row per method."""
    pooled = pooled_pipeline(grid)
    if not pooled:
        return None
    rows = ["| pair " + PIPELINE_COLUMNS.replace("| seeds |", "| seeds (runs) |"), "|---|---|---|---|---|---|---|"]
    rows += [row for key, r in grid.items() for row in _pair_rows(r, f"| {key} ")]
    n = sum(r.get("pipeline") is not None for r in grid.values())
    for name, e in pooled.items():
        as_row = {**e, "seeds": e["runs"], "seeds_above": e["pairs_above"]}
        rows.append(f"| **pooled, {n} pairs** " + _pipeline_row(name, as_row, unit="pairs"))
    caption = (f"Each pair's demo pipeline run once on its evaluation states ({n} of {len(grid)} pairs have it; "
               f"`gpayn_policies.pipeline_eval`); per run the mean of its last {LAST_K} evaluations minus the "
               "pipeline's success on those states, with a Student-t interval across seeds, and pooled over the "
               "runs of those pairs. \"above\": seeds (pairs, pooled) whose mean is above the pipeline.")
    return "Against the demo pipeline on the evaluation states", caption, "\n".join(rows)
