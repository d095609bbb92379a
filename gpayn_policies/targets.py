"""``python -m gpayn_policies.targets GRID``: the learning issue's evidence targets, checked from a grid's results.

The targets say what "G-PAYN above its own demonstrations" means on the paper's three highlighted pairs, each
decided from the runs' ``results.json`` alone (never from a log or a plot):

1. on every pair, the method's last-3 mean success >= the demo pipeline's success on the same evaluation states;
2. pooled over the runs of those pairs, the 95 % lower bound of (last-3 mean - pipeline) >= -0.05;
3. no run ends more than 0.25 below its own best evaluation (a learned grasp is kept, not found and lost);
4. the method minus its baseline (SAC: the same core without demos) > 0 with Welch p < 0.05, pooled;
5. the method's successful grasps take <= 150 steps on average (the paper: ~100, the scripted pipeline ~610).

Each target prints as met or missed with the margin, and ``targets.md`` in the grid folder keeps the table.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from envs.errors import GpaynError, cli_main
from gpayn_policies.results import LAST_K, pooled_comparison, pooled_pipeline

HIGHLIGHTED = ("004_sugar_box__superquadric", "021_bleach_cleanser__superquadric", "010_potted_meat_can__vgn")
"""The pairs the paper's text singles out (its Fig.-5 discussion)."""


@dataclass(frozen=True)
class Bars:
    """The thresholds of the targets (the issue's numbers)."""

    pooled_lower_bound: float = -0.05
    max_drop_from_best: float = 0.25
    baseline_p: float = 0.05
    max_grasp_steps: float = 150.0


@dataclass(frozen=True)
class Target:
    name: str
    value: str
    bar: str
    met: bool


def check(grid: dict[str, dict], method: str = "gpayn", baseline: str = "sac", bars: Bars = Bars()) -> list[Target]:
    """The targets for ``method`` over the pairs of ``grid`` (pair key -> that pair's ``results.json``)."""
    for key, r in grid.items():
        if method not in r.get("methods", {}):
            raise GpaynError(f"{key} has no {method!r} runs (it has: {', '.join(r.get('methods', {})) or 'none'})")
        if not r.get("pipeline"):
            raise GpaynError(f"{key} has no demo pipeline on its evaluation states: run "
                             "`python -m gpayn_policies.pipeline_eval` or the experiment's --report-only first")
    out = []
    for key, r in grid.items():
        d = r["methods"][method]["summary"]["vs_pipeline"]
        mean = d["pipeline_success"] + d["difference_mean"]
        out.append(Target(f"{key}: last-{LAST_K} mean >= pipeline", f"{mean:.2f} ({d['seeds']} seeds)",
                          f">= {d['pipeline_success']:.2f}", mean >= d["pipeline_success"]))
    pooled = pooled_pipeline({k: {**r, "methods": {method: r["methods"][method]}} for k, r in grid.items()})[method]
    lo, hi = pooled["difference_ci95"]
    out.append(Target(f"pooled last-{LAST_K} - pipeline, 95 % lower bound",
                      f"{pooled['difference_mean']:+.2f} [{lo:+.2f}, {hi:+.2f}] ({pooled['runs']} runs)",
                      f">= {bars.pooled_lower_bound:+.2f}", lo >= bars.pooled_lower_bound))
    drops = [(c["success"][-1] - max(c["success"]), f"{key} seed {s}") for key, r in grid.items()
             for s, c in r["methods"][method]["seeds"].items() if c["success"]]
    worst, where = min(drops)
    out.append(Target("largest drop from a run's best evaluation to its last", f"{-worst:.2f} ({where})",
                      f"<= {bars.max_drop_from_best:.2f}", -worst <= bars.max_drop_from_best))
    pair = {k: {**r, "methods": {m: r["methods"][m] for m in (method, baseline) if m in r["methods"]}}
            for k, r in grid.items()}
    vs = pooled_comparison(pair).get(baseline, {})
    if "welch_p" in vs:
        dlo, dhi = vs["difference_ci95"]
        out.append(Target(f"{method} - {baseline}, pooled", f"{vs['difference']:+.2f} [{dlo:+.2f}, {dhi:+.2f}], "
                          f"p = {vs['welch_p']:.3g} ({vs['runs']} {baseline} runs)",
                          f"> 0, p < {bars.baseline_p}", vs["difference"] > 0 and vs["welch_p"] < bars.baseline_p))
    else:
        out.append(Target(f"{method} - {baseline}, pooled", f"too few {baseline} runs", "> 0", False))
    lengths = [v for r in grid.values() for c in r["methods"][method]["seeds"].values()
               for v in c["mean_length_success"][-LAST_K:] if v is not None]
    mean_len = float(np.mean(lengths)) if lengths else float("nan")
    out.append(Target(f"mean length of successful grasps, last {LAST_K} evaluations", f"{mean_len:.0f} steps",
                      f"<= {bars.max_grasp_steps:.0f}", bool(lengths) and mean_len <= bars.max_grasp_steps))
    return out


def table(targets: list[Target], method: str) -> str:
    lines = [f"| target ({method}) | measured | bar | met |", "|---|---|---|---|"]
    lines += [f"| {t.name} | {t.value} | {t.bar} | {'yes' if t.met else '**no**'} |" for t in targets]
    return "\n".join(lines)


def load_grid(folder: Path, pairs: list[str]) -> dict[str, dict]:
    """Each pair's ``results.json`` from ``folder/<pair>/`` (a grid or a folder of pair folders)."""
    grid = {}
    for key in pairs:
        path = folder / key / "results.json"
        if not path.is_file():
            raise GpaynError(f"{path} not found: is {folder} a grid folder with one folder per pair?")
        try:
            grid[key] = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise GpaynError(f"{path} is not valid JSON ({exc.msg}, line {exc.lineno})") from None
    return grid


@cli_main()
def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gpayn_policies.targets", description=__doc__.split("\n")[0])
    p.add_argument("grid", type=Path, help="grid folder with one folder per pair (e.g. docs/results/grid_cpu)")
    p.add_argument("--pairs", default=",".join(HIGHLIGHTED), help="comma-separated pair folders (default: the "
                   "paper's three highlighted pairs)")
    p.add_argument("--method", default="gpayn")
    p.add_argument("--baseline", default="sac")
    a = p.parse_args(argv)
    pairs = [k for k in a.pairs.split(",") if k]
    targets = check(load_grid(a.grid, pairs), a.method, a.baseline)
    text = table(targets, a.method)
    print(text)
    command = " ".join(sys.argv[1:] if argv is None else argv)
    (a.grid / "targets.md").write_text(f"# Evidence targets: {', '.join(pairs)}\n\n"
                                       f"`python -m gpayn_policies.targets {command}`\n\n{text}\n")
    met = sum(t.met for t in targets)
    print(f"{met} of {len(targets)} targets met; wrote {a.grid / 'targets.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
