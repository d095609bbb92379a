"""``python -m gpayn_policies.experiment``: the paper's Fig.-5 comparison for one object x grasp generator.

1. collect the demo dataset (or reuse it: same config and at least the budget's episodes; a hub revision can be
   given with ``--dataset-revision``), and take the demo pipeline's success rate from it;
2. train every method with the same seed (``--parallel`` runs at a time, one process each);
3. write ``<out>/``: ``metrics/<method>.csv``, ``comparison.png`` (success vs env steps, demo pipeline as a line),
   ``results.md`` / ``results.html`` (final and best success, steps to reach the demo pipeline's success, mean
   length of successful grasps) and ``cards/<method>.md``; every artefact names the budget.

Budgets and settings come from ``configs/experiments/<object>__<generator>.yaml`` (``cpu`` or ``paper``).
"""

from __future__ import annotations

import argparse
import base64
import csv
import json
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import yaml

from envs.errors import GpaynError

CONFIG_DIR = Path(__file__).resolve().parents[1] / "configs" / "experiments"


def load_experiment(obj: str, generator: str, budget: str) -> dict:
    path = CONFIG_DIR / f"{obj}__{generator}.yaml"
    if not path.is_file():
        have = sorted(p.stem for p in CONFIG_DIR.glob("*.yaml"))
        raise GpaynError(f"no experiment config {path.name}; available: {', '.join(have)}")
    exp = yaml.safe_load(path.read_text())
    if budget not in exp["budgets"]:
        raise GpaynError(f"unknown budget {budget!r}; valid choices: {', '.join(exp['budgets'])}")
    return exp


def ensure_dataset(obj: str, generator: str, episodes: int, workers: int, seed: int, root: Path,
                   clip: bool = False) -> Path:
    """Collect (or top up / reuse) the demo dataset through the collection CLI (``clip``: with CLIP embeddings, which
    vision-mode training needs)."""
    repo = f"local/{obj}__{generator}"
    cmd = [sys.executable, "-m", "gpayn_data.collect", "--repo", repo, "--root", str(root), "--object", obj,
           "--generator", generator, "--episodes", str(episodes), "--workers", str(workers), "--seed", str(seed)]
    if clip:
        cmd.append("--clip")
    if (root / "meta/info.json").is_file():
        cmd.append("--resume")
    proc = subprocess.run(cmd, text=True)
    if proc.returncode != 0:
        raise GpaynError(f"demo collection failed (exit {proc.returncode}): {' '.join(cmd)}")
    return root


def train_config(budget: dict, method: str, obj: str, generator: str, seed: int, budget_name: str, run: Path,
                 data_root: Path) -> dict:
    """The training config of one method in one budget: the budget's ``train`` section, its shared ``sac`` options
    and the method's own overrides (``methods: {awac: {...}}``)."""
    from gpayn_policies.methods import get as get_method

    train = dict(budget["train"])
    per_method = train.pop("methods", {}) or {}
    cfg = {**train, "method": method, "object": obj, "generator": generator, "seed": seed, "budget": budget_name,
           "output": str(run), "sac": {**train.get("sac", {}), **per_method.get(method, {})}}
    if get_method(method).demos != "none":
        cfg.update(dataset=f"local/{obj}__{generator}", dataset_root=str(data_root))
    return cfg


def steps_to_reach(history: list[dict], target: float) -> int | None:
    for h in history:
        if h["success_rate"] >= target:
            return int(h["step"])
    return None


def _read_history(run: Path) -> list[dict]:
    path = run / "metrics.jsonl"
    return [json.loads(x) for x in path.read_text().splitlines()] if path.is_file() else []


def results_table(curves: dict[str, list[dict]], demo_rate: float, demo_len: float, budget: str) -> str:
    lines = [f"Budget: **{budget}**" + (" (reduced CPU settings, not the paper's)" if budget == "cpu" else ""), "",
             "| method | final success | best success | steps to reach demo success "
             f"({demo_rate:.2f}) | mean length of successful eval grasps | env steps |",
             "|---|---|---|---|---|---|"]
    for m, h in curves.items():
        if not h:
            lines.append(f"| {m} | (no evaluation) | | | | |")
            continue
        reach = steps_to_reach(h, demo_rate)
        lens = [x["mean_steps_to_success"] for x in h if x["mean_steps_to_success"] == x["mean_steps_to_success"]]
        lines.append(f"| {m} | {h[-1]['success_rate']:.2f} | {max(x['success_rate'] for x in h):.2f} | "
                     f"{reach if reach is not None else 'not reached'} | "
                     f"{(f'{lens[-1]:.0f}' if lens else '-')} | {h[-1]['step']} |")
    lines.append(f"| demo pipeline | {demo_rate:.2f} | | | {demo_len:.0f} | |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gpayn_policies.experiment", description=__doc__.splitlines()[0])
    ap.add_argument("--object", default="004_sugar_box")
    ap.add_argument("--generator", default="superquadric")
    ap.add_argument("--methods", default="gpayn,sac,oerld,awac")
    ap.add_argument("--budget", default="cpu")
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--parallel", type=int, default=None, help="methods trained at the same time")
    ap.add_argument("--steps", type=int, default=None, help="override the budget's env steps per method")
    a = ap.parse_args(argv)
    try:
        exp = load_experiment(a.object, a.generator, a.budget)
        from gpayn_policies.methods import available

        methods = [m for m in a.methods.split(",") if m]
        bad = sorted(set(methods) - set(available()))
        if bad:
            raise GpaynError(f"unknown methods {bad}; valid choices: {', '.join(available())}")
    except GpaynError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    b = exp["budgets"][a.budget]
    seed = exp.get("seed", 0) if a.seed is None else a.seed
    out = a.out or Path("outputs/experiments") / f"{a.object}__{a.generator}__{a.budget}"
    (out / "metrics").mkdir(parents=True, exist_ok=True)
    (out / "cards").mkdir(exist_ok=True)
    t0 = time.time()
    data_root = Path("datasets/local") / f"{a.object}__{a.generator}"
    ensure_dataset(a.object, a.generator, b["demo_episodes"], b.get("workers", 1), seed, data_root,
                   clip=b["train"].get("obs") == "vision")
    from gpayn_data.metadata import episodes

    eps = episodes(root=data_root)
    demo_rate = float(eps["success"].mean())
    demo_len = float(eps.loc[eps["success"].astype(bool), "length"].mean()) if eps["success"].any() else float("nan")
    collect_s = time.time() - t0
    if a.steps:
        b = {**b, "train": {**b["train"], "steps": a.steps}}
    runs: dict[str, Path] = {}

    def run_method(method: str) -> int:
        run = out / "runs" / method
        cfg = train_config(b, method, a.object, a.generator, seed, a.budget, run, data_root)
        run.mkdir(parents=True, exist_ok=True)
        cfg_path = run / "experiment_train.yaml"
        cfg_path.write_text(yaml.safe_dump(cfg))
        cmd = [sys.executable, "-m", "gpayn_policies.train", "--config", str(cfg_path)]
        if (run / "checkpoints" / "last").exists():
            cmd.append("--resume")
        runs[method] = run
        with (run / "train.log").open("w") as log:
            return subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT).returncode

    with ThreadPoolExecutor(max_workers=a.parallel or b.get("parallel_methods", 1)) as pool:
        codes = dict(zip(methods, pool.map(run_method, methods), strict=True))
    curves = {m: _read_history(runs[m]) for m in methods}
    for m in methods:
        if curves[m]:
            with (out / "metrics" / f"{m}.csv").open("w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=list(curves[m][0]))
                w.writeheader()
                w.writerows(curves[m])
        card = runs[m] / "checkpoints" / "last" / "README.md"
        if card.is_file():
            (out / "cards" / f"{m}.md").write_text(card.read_text())
    from gpayn_policies.plots import comparison

    label = "CPU budget (reduced: state obs, 2x256 nets, short runs)" if a.budget == "cpu" else "paper budget"
    comparison(curves, demo_rate, out / "comparison.png", f"{a.object} / {a.generator}\n{label}, seed {seed}")
    wall = time.time() - t0
    table = results_table(curves, demo_rate, demo_len, a.budget)
    cmdline = "python -m gpayn_policies.experiment " + " ".join(argv if argv is not None else sys.argv[1:])
    md = (f"# {a.object} / {a.generator} — {a.budget} budget\n\n`{cmdline}`\n\nseed {seed}; wall-clock {wall / 60:.1f}"
          f" min (demo collection {collect_s / 60:.1f} min, {len(eps)} demos); exit codes {codes}\n\n{table}\n\n"
          "![comparison](comparison.png)\n")
    (out / "results.md").write_text(md)
    png = base64.b64encode((out / "comparison.png").read_bytes()).decode()
    html_rows = "".join(f"<tr>{''.join(f'<td>{c.strip()}</td>' for c in r.strip('|').split('|'))}</tr>"
                        for r in table.splitlines()[2:] if not r.startswith("|---"))
    (out / "results.html").write_text(
        f"<html><head><meta charset='utf-8'><title>{a.object} / {a.generator}</title></head><body>"
        f"<h1>{a.object} / {a.generator} — {a.budget} budget</h1><p><code>{cmdline}</code></p>"
        f"<p>seed {seed}; wall-clock {wall / 60:.1f} min</p><table border='1'>{html_rows}</table>"
        f"<img src='data:image/png;base64,{png}'/></body></html>")
    print(table)
    print(f"wrote {out}/results.md, results.html, comparison.png ({wall / 60:.1f} min)")
    return 0 if all(c == 0 for c in codes.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
