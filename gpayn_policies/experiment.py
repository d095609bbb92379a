"""``python -m gpayn_policies.experiment``: the paper's Fig.-5 comparison for one object x grasp generator.

1. collect the demo dataset (or reuse it: same config and at least the budget's episodes; a hub revision can be
   given with ``--dataset-revision``), and take the demo pipeline's success rate from it;
2. train every method with every seed (``--seeds 0,1,2``; ``--parallel`` runs at a time, one process each; a run
   with a checkpoint is resumed, a finished one skipped);
3. write ``<out>/``: ``metrics/<method>__seed<k>.csv``, ``comparison.png`` (mean success across seeds with a 95 %
   band, demo pipeline as a line), ``results.json`` (``gpayn_policies.results``), ``results.md`` /
   ``results.html`` (final success and the mean of the last 3 evaluations with 95 % intervals across seeds, steps
   to reach the demo pipeline's success, mean length of successful grasps) and ``cards/``; every artefact names the
   budget.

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
                 data_root: Path, variant: dict | None = None) -> dict:
    """The training config of one method in one budget: the budget's ``train`` section, its shared ``sac`` options,
    the method's own overrides (``methods: {awac: {...}}``) and, last, a ``--variant``'s fields (a ``TrainConfig``
    field, e.g. ``reward``, goes to the top level; any other to the method's config)."""
    from dataclasses import fields

    from gpayn_policies.methods import get as get_method
    from gpayn_policies.train_config import TrainConfig

    train = dict(budget["train"])
    per_method = train.pop("methods", {}) or {}
    top = {f.name for f in fields(TrainConfig)} - {"sac", "method"}
    variant = variant or {}
    cfg = {**train, "method": method, "object": obj, "generator": generator, "seed": seed, "budget": budget_name,
           "output": str(run), "sac": {**train.get("sac", {}), **per_method.get(method, {}),
                                      **{k: v for k, v in variant.items() if k not in top}},
           **{k: v for k, v in variant.items() if k in top}}
    if get_method(method).demos != "none":
        cfg.update(dataset=f"local/{obj}__{generator}", dataset_root=str(data_root))
    return cfg


def _read_history(run: Path) -> list[dict]:
    path = run / "metrics.jsonl"
    return [json.loads(x) for x in path.read_text().splitlines()] if path.is_file() else []


def parse_variant(text: str) -> tuple[str, str, dict]:
    """``LABEL=METHOD:key=value,key=value`` -> (label, method, fields); values are read as YAML (1e-3, true, ...)."""
    label, sep, rest = text.partition("=")
    method, _, spec = rest.partition(":")
    if not sep or not label or not method or "/" in label:
        raise GpaynError(f"--variant must look like LABEL=METHOD:key=value,key=value, got {text!r}")
    fields = {}
    for item in filter(None, spec.split(",")):
        key, eq, value = item.partition("=")
        if not eq or not key:
            raise GpaynError(f"--variant field {item!r} must be key=value (in {text!r})")
        fields[key.strip()] = yaml.safe_load(value)
    return label, method, fields


def _seeds(text: str) -> list[int]:
    try:
        seeds = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise GpaynError(f"--seeds must be comma-separated integers, got {text!r}") from None
    if not seeds or len(set(seeds)) != len(seeds):
        raise GpaynError(f"--seeds needs distinct integers, got {text!r}")
    return seeds


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gpayn_policies.experiment", description=__doc__.splitlines()[0])
    ap.add_argument("--object", default="004_sugar_box", help="YCB object (a configs/experiments/ pair)")
    ap.add_argument("--generator", default="superquadric", help="grasp generator: superquadric or vgn")
    ap.add_argument("--methods", default="gpayn,sac,oerld,awac", help="comma-separated registered methods")
    ap.add_argument("--variant", action="append", default=[], metavar="LABEL=METHOD:key=value,...",
                    help="also run METHOD with these config fields, shown as LABEL (repeatable; for ablations), e.g. "
                         "gpayn_ln=gpayn:critic_layer_norm=true")
    ap.add_argument("--budget", default="cpu", help="cpu (reduced, 2 CPU cores) or paper (one GPU)")
    ap.add_argument("--seeds", default=None, help="comma-separated training seeds, e.g. 0,1,2 (default: the config's)")
    ap.add_argument("--out", type=Path, default=None,
                    help="output folder (default outputs/experiments/<pair>__<budget>)")
    ap.add_argument("--parallel", type=int, default=None, help="training runs at the same time (default: the budget's)")
    ap.add_argument("--steps", type=int, default=None, help="override the budget's env steps per run")
    ap.add_argument("--eval-every", type=int, default=None, help="override the budget's evaluation interval")
    ap.add_argument("--eval-episodes", type=int, default=None, help="override the budget's episodes per evaluation")
    ap.add_argument("--demo-episodes", type=int, default=None, help="override the budget's demo dataset size")
    a = ap.parse_args(argv)
    try:
        exp = load_experiment(a.object, a.generator, a.budget)
        from gpayn_policies.methods import available

        methods = [m for m in a.methods.split(",") if m]
        variants = {label: (method, fields) for label, method, fields in map(parse_variant, a.variant)}
        bad = sorted((set(methods) | {m for m, _ in variants.values()}) - set(available()))
        if bad:
            raise GpaynError(f"unknown methods {bad}; valid choices: {', '.join(available())}")
        clash = sorted(set(variants) & set(available()))
        if clash:
            raise GpaynError(f"--variant labels {clash} are method names; pick other labels")
        methods += [v for v in variants if v not in methods]
        seeds = _seeds(a.seeds) if a.seeds is not None else [int(exp.get("seed", 0))]
        for flag in ("steps", "eval_every", "eval_episodes", "demo_episodes", "parallel"):
            if getattr(a, flag) is not None and getattr(a, flag) < 1:
                raise GpaynError(f"--{flag.replace('_', '-')} must be >= 1, got {getattr(a, flag)}")
    except GpaynError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    b = exp["budgets"][a.budget]
    overrides = {k: getattr(a, k) for k in ("steps", "eval_every", "eval_episodes") if getattr(a, k) is not None}
    b = {**b, "train": {**b["train"], **overrides}}
    demo_episodes = a.demo_episodes or b["demo_episodes"]
    out = a.out or Path("outputs/experiments") / f"{a.object}__{a.generator}__{a.budget}"
    (out / "metrics").mkdir(parents=True, exist_ok=True)
    (out / "cards").mkdir(exist_ok=True)
    t0 = time.time()
    data_root = Path("datasets/local") / f"{a.object}__{a.generator}"
    ensure_dataset(a.object, a.generator, demo_episodes, b.get("workers", 1), int(exp.get("seed", 0)), data_root,
                   clip=b["train"].get("obs") == "vision")
    from gpayn_data.metadata import episodes

    eps = episodes(root=data_root)
    demo_rate = float(eps["success"].mean())
    demo_len = float(eps.loc[eps["success"].astype(bool), "length"].mean()) if eps["success"].any() else float("nan")
    collect_s = time.time() - t0
    jobs = [(m, s) for s in seeds for m in methods]

    def run_one(job: tuple[str, int]) -> int:
        label, seed = job
        method, fields = variants.get(label, (label, {}))
        run = out / "runs" / label / f"seed{seed}"
        cfg = train_config(b, method, a.object, a.generator, seed, a.budget, run, data_root, fields)
        run.mkdir(parents=True, exist_ok=True)
        cfg_path = run / "experiment_train.yaml"
        cfg_path.write_text(yaml.safe_dump(cfg))
        cmd = [sys.executable, "-m", "gpayn_policies.train", "--config", str(cfg_path)]
        if (run / "checkpoints" / "last").exists():
            cmd.append("--resume")
        with (run / "train.log").open("a") as log:
            code = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT).returncode
        print(f"  {label} seed {seed}: exit {code} ({(time.time() - t0) / 60:.1f} min)", flush=True)
        return code

    print(f"{len(jobs)} runs ({', '.join(methods)} x seeds {seeds}), {a.parallel or b.get('parallel_methods', 1)} "
          "at a time", flush=True)
    with ThreadPoolExecutor(max_workers=a.parallel or b.get("parallel_methods", 1)) as pool:
        codes = dict(zip(jobs, pool.map(run_one, jobs), strict=True))
    histories = {m: {s: _read_history(out / "runs" / m / f"seed{s}") for s in seeds} for m in methods}
    for (m, s), h in ((k, histories[k[0]][k[1]]) for k in jobs):
        if h:
            with (out / "metrics" / f"{m}__seed{s}.csv").open("w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=list(h[0]))
                w.writeheader()
                w.writerows({k: r.get(k) for k in h[0]} for r in h)
        card = out / "runs" / m / f"seed{s}" / "checkpoints" / "last" / "README.md"
        if card.is_file():
            (out / "cards" / f"{m}__seed{s}.md").write_text(card.read_text())
    from gpayn_policies.plots import comparison
    from gpayn_policies.results import build_results, results_table

    results = build_results(histories, demo_rate, demo_len, a.budget)
    (out / "results.json").write_text(json.dumps(results, indent=1))
    label = "CPU budget (reduced: state obs, 2x256 nets, short runs)" if a.budget == "cpu" else "paper budget"
    comparison(results, out / "comparison.png", f"{a.object} / {a.generator}\n{label}, seeds {seeds}")
    wall = time.time() - t0
    table = results_table(results)
    cmdline = "python -m gpayn_policies.experiment " + " ".join(argv if argv is not None else sys.argv[1:])
    failed = {f"{m}/seed{s}": c for (m, s), c in codes.items() if c != 0}
    md = (f"# {a.object} / {a.generator} — {a.budget} budget\n\n`{cmdline}`\n\nseeds {seeds}; wall-clock "
          f"{wall / 60:.1f} min (demo collection {collect_s / 60:.1f} min, {len(eps)} demos); failed runs: "
          f"{failed or 'none'}\n\n{table}\n\n![comparison](comparison.png)\n")
    (out / "results.md").write_text(md)
    png = base64.b64encode((out / "comparison.png").read_bytes()).decode()
    html_rows = "".join(f"<tr>{''.join(f'<td>{c.strip()}</td>' for c in r.strip('|').split('|'))}</tr>"
                        for r in table.splitlines()[2:] if not r.startswith("|---"))
    (out / "results.html").write_text(
        f"<html><head><meta charset='utf-8'><title>{a.object} / {a.generator}</title></head><body>"
        f"<h1>{a.object} / {a.generator} — {a.budget} budget</h1><p><code>{cmdline}</code></p>"
        f"<p>seeds {seeds}; wall-clock {wall / 60:.1f} min</p><table border='1'>{html_rows}</table>"
        f"<img src='data:image/png;base64,{png}'/></body></html>")
    print(table)
    print(f"wrote {out}/results.md, results.html, results.json, comparison.png ({wall / 60:.1f} min)")
    return 0 if not failed else 1


if __name__ == "__main__":
    sys.exit(main())
