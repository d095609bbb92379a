"""``python -m gpayn_policies.experiment``: the paper's Fig.-5 comparison, for one object x grasp generator or a grid.

1. collect each pair's demo dataset once (or reuse it: same config and at least the budget's episodes), as a Dask
   task, and take the demo pipeline's success rate from it; run the pipeline once on the evaluation's own states
   (``gpayn_policies.pipeline_eval``, another task; reused while its states and software stay the same);
2. train every method (and ``--variant``) with every seed, one Dask task per run (``gpayn_policies/grid.py``: a
   local cluster on 127.0.0.1 with ``--parallel`` worker processes, or ``--scheduler ADDRESS``); a run with a
   checkpoint is resumed, a finished one skipped, a failed one retried once and then reported;
3. write, per pair, ``metrics/<method>__seed<k>.csv``, ``comparison.png`` (mean success across seeds with a 95 %
   band, demo pipeline as a line), ``results.json`` (``gpayn_policies.results``), ``results.md`` /
   ``results.html`` (with each method minus the pipeline on the evaluation states) and ``cards/``; for a grid
   (``--object all``, ``--generator all`` or lists) each pair gets its folder and the grid its ``grid.png`` (one
   panel per pair), ``grid.md`` / ``grid.html`` and one ``results.json`` keyed by ``"<object>__<generator>"``.
   Every artefact names the budget.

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
from pathlib import Path

import yaml

from envs.errors import GpaynError, cli_main
from gpayn_data.transitions import is_dataset

CONFIG_DIR = Path(__file__).resolve().parents[1] / "configs" / "experiments"
TRAIN_OVERRIDES = ("steps", "eval_every", "eval_episodes", "max_episode_steps")
"""The ``--flags`` that override the budget's ``train`` section (each >= 1)."""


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
    if is_dataset(root):
        cmd.append("--resume")
    proc = subprocess.run(cmd, text=True)
    if proc.returncode != 0:
        raise GpaynError(f"demo collection failed (exit {proc.returncode}): {' '.join(cmd)}")
    return root


def train_config(budget: dict, method: str, obj: str, generator: str, seed: int, budget_name: str, run: Path,
                 data_root: Path, variant: dict | None = None) -> dict:
    """The training config of one method in one budget (``TrainConfig.from_dict`` reads it): the budget's ``train``
    section, whose ``sac`` options (the SAC core's, shared by every method) and the method's own overrides
    (``methods: {awac: {...}}``) make the method's config, and, last, a ``--variant``'s fields (a ``TrainConfig``
    field, e.g. ``reward``, goes to the top level; any other to the method's config)."""
    from dataclasses import fields

    from gpayn_policies.methods import get as get_method
    from gpayn_policies.train_config import TrainConfig

    train = dict(budget["train"])
    per_method = train.pop("methods", {}) or {}
    shared = train.pop("sac", {}) or {}
    top = {f.name for f in fields(TrainConfig)} - {"method"}
    variant = variant or {}
    cfg = {**train, "method": {"name": method, **shared, **per_method.get(method, {}),
                               **{k: v for k, v in variant.items() if k not in top}},
           "object": obj, "generator": generator, "seed": seed, "budget": budget_name, "output": str(run),
           **{k: v for k, v in variant.items() if k in top}}
    if get_method(method).demos != "none":
        cfg.update(dataset=f"local/{obj}__{generator}", dataset_root=str(data_root))
    return cfg


TEXT_COLUMNS = frozenset({"eval_causes", "eval_states"})
"""Metrics columns that stay text when read back from a CSV (``eval_states`` is digits, one per state)."""


def _cell(key: str, value: str) -> object:
    if key in TEXT_COLUMNS:
        return value
    if value == "":
        return None
    try:
        return int(value)
    except ValueError:
        return float(value)


def _read_history(folder: Path, method: str, seed: int) -> list[dict]:
    """A run's evaluations: its folder's ``metrics.jsonl``, else the pair folder's ``metrics/<m>__seed<s>.csv``
    (what a committed pair folder keeps), so a pair finished over several sittings reports from its commits alone."""
    path = folder / "runs" / method / f"seed{seed}" / "metrics.jsonl"
    if path.is_file():
        return [json.loads(x) for x in path.read_text().splitlines()]
    kept = folder / "metrics" / f"{method}__seed{seed}.csv"
    if not kept.is_file():
        return []
    with kept.open(newline="") as f:
        return [{k: _cell(k, v) for k, v in row.items()} for row in csv.DictReader(f)]


def _split_fields(spec: str) -> list[str]:
    """Split ``a=1,b=[2,3]`` at the commas outside brackets."""
    items, depth, cur = [], 0, ""
    for ch in spec:
        depth += {"[": 1, "(": 1, "{": 1, "]": -1, ")": -1, "}": -1}.get(ch, 0)
        if ch == "," and depth == 0:
            items.append(cur)
            cur = ""
        else:
            cur += ch
    return [x for x in [*items, cur] if x]


def parse_variant(text: str) -> tuple[str, str, dict]:
    """``LABEL=METHOD:key=value,key=value`` -> (label, method, fields); values are read as YAML (1e-3, true,
    [64,64], ...)."""
    label, sep, rest = text.partition("=")
    method, _, spec = rest.partition(":")
    if not sep or not label or not method or "/" in label:
        raise GpaynError(f"--variant must look like LABEL=METHOD:key=value,key=value, got {text!r}")
    fields = {}
    for item in _split_fields(spec):
        key, eq, value = item.partition("=")
        if not eq or not key:
            raise GpaynError(f"--variant field {item!r} must be key=value (in {text!r})")
        try:
            fields[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError:
            raise GpaynError(f"--variant value {value!r} of {key!r} is not valid YAML (in {text!r})") from None
    return label, method, fields


def _seeds(text: str) -> list[int]:
    try:
        seeds = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise GpaynError(f"--seeds must be comma-separated integers, got {text!r}") from None
    if not seeds or len(set(seeds)) != len(seeds):
        raise GpaynError(f"--seeds needs distinct integers, got {text!r}")
    return seeds


def configured_pairs() -> list[tuple[str, str]]:
    """Every (object, generator) pair with a config in ``configs/experiments/``, sorted."""
    return sorted(tuple(p.stem.split("__")) for p in CONFIG_DIR.glob("*.yaml"))


def _pairs(objects: str, generators: str) -> list[tuple[str, str]]:
    """The (object, generator) pairs asked for: ``all`` or comma-separated lists, each with a config."""
    have = configured_pairs()
    objs = sorted({o for o, _ in have}) if objects == "all" else [x for x in objects.split(",") if x]
    gens = sorted({g for _, g in have}) if generators == "all" else [x for x in generators.split(",") if x]
    missing = [f"{o}__{g}" for o in objs for g in gens if (o, g) not in have]
    if missing or not objs or not gens:
        raise GpaynError(f"no experiment config for {', '.join(missing) or 'that selection'}; available: "
                         f"{', '.join(f'{o}__{g}' for o, g in have)}")
    return [(o, g) for o in objs for g in gens]


def write_pair_report(folder: Path, obj: str, generator: str, labels: list[str], seeds: list[int], budget: str,
                      dataset: dict, cmdline: str, wall_s: float, failed: dict[str, str],
                      pipeline: dict | None = None) -> dict:
    """Per-pair artefacts from the run folders (metrics CSVs, cards, results.json/md/html, comparison.png);
    ``pipeline``: the demo pipeline on the evaluation states (``gpayn_policies.pipeline_eval``)."""
    from gpayn_policies.provenance import read_software
    from gpayn_policies.results import build_results

    (folder / "metrics").mkdir(parents=True, exist_ok=True)
    (folder / "cards").mkdir(exist_ok=True)
    software = []  # each card's record of the versions its run was trained with
    histories = {m: {s: _read_history(folder, m, s) for s in seeds} for m in labels}
    for m in labels:
        for s in seeds:
            h = histories[m][s]
            if h:
                with (folder / "metrics" / f"{m}__seed{s}.csv").open("w", newline="") as f:
                    w = csv.DictWriter(f, fieldnames=list(h[0]))
                    w.writeheader()
                    w.writerows({k: r.get(k) for k in h[0]} for r in h)
            card, kept = folder / "runs" / m / f"seed{s}" / "checkpoints" / "last" / "README.md", \
                folder / "cards" / f"{m}__seed{s}.md"
            if card.is_file():
                kept.write_text(card.read_text())
            if h and kept.is_file():  # the run's card, or the one a committed pair folder kept
                software.append(read_software(kept))
    results = build_results(histories, dataset.get("demo_success", float("nan")),
                            dataset.get("demo_mean_length", float("nan")), budget, software, pipeline)
    note = (f"seeds {seeds}; wall-clock {wall_s / 60:.1f} min; {dataset.get('episodes', '?')} demos; failed runs: "
            f"{failed or 'none'}")
    render_pair_report(folder, results, obj, generator, cmdline, note)
    return results


def render_pair_report(folder: Path, results: dict, obj: str, generator: str, cmdline: str, note: str) -> None:
    """A pair's ``results.json``, ``comparison.png`` and ``results.md`` / ``results.html`` from its results;
    ``note`` is the line under the command (seeds, wall-clock, demos, failed runs)."""
    from gpayn_policies.plots import comparison
    from gpayn_policies.provenance import describe
    from gpayn_policies.results import pipeline_section, results_table

    budget = results["budget"]
    seeds = sorted({int(s) for m in results["methods"].values() for s in m["seeds"]})
    software_line = describe(results.get("software", []), results.get("software_unrecorded", 0))
    (folder / "results.json").write_text(json.dumps(results, indent=1))
    label = "CPU budget (reduced: state obs, 2x256 nets, short runs)" if budget == "cpu" else "paper budget"
    comparison(results, folder / "comparison.png", f"{obj} / {generator}\n{label}, seeds {seeds}")
    table = results_table(results)
    sections = [x for x in (pipeline_section(results),) if x]
    title = f"{obj} / {generator} — {budget} budget"
    md = (f"# {title}\n\n`{cmdline}`\n\n{note}\n\n{software_line}\n\n{table}\n\n![comparison](comparison.png)\n"
          + _md_sections(sections))
    (folder / "results.md").write_text(md)
    (folder / "results.html").write_text(_html(title, cmdline, table, folder / "comparison.png",
                                               f"{note}; {software_line}", sections))
    print(table)
    for heading, _, t in sections:
        print(f"{heading}:\n{t}")


def rewrite_pair_report(folder: Path, pipeline: dict) -> dict:
    """Store ``pipeline`` in a pair folder's ``results.json`` and rewrite its reports from that file alone (no run
    folders needed: committed results keep only results.json, metrics and cards); the command and note of the
    existing ``results.md`` are kept, since they describe the runs."""
    from gpayn_policies.results import with_pipeline

    results = with_pipeline(json.loads((folder / "results.json").read_text()), pipeline)
    md = folder / "results.md"
    parts = md.read_text().split("\n\n") if md.is_file() else []
    ours = len(parts) > 2 and parts[1].startswith("`")  # the header render_pair_report writes
    cmdline, note = (parts[1].strip("`"), parts[2]) if ours else ("(not recorded)", "(not recorded)")
    render_pair_report(folder, results, pipeline["object"], pipeline["generator"], cmdline, note)
    return results


def _md_sections(sections: list[tuple[str, str, str]]) -> str:
    return "".join(f"\n## {heading}\n\n" + (f"{caption}\n\n" if caption else "") + f"{table}\n"
                   for heading, caption, table in sections)


def pair_pipelines(pairs: list[tuple[str, str]], budgets: dict[str, dict], pair_dirs: dict[str, Path],
                   ) -> tuple[dict[str, dict], dict[str, dict]]:
    """Per pair, the demo pipeline entry its ``results.json`` already holds for these evaluation states and this
    software (reused), and the ``pipeline_key`` of each pair that needs a run (``gpayn_policies.pipeline_eval``)."""
    from gpayn_policies.pipeline_eval import is_cached, pipeline_key

    have, todo = {}, {}
    for o, g in pairs:
        key, train = f"{o}__{g}", budgets[f"{o}__{g}"]["train"]
        want = pipeline_key(o, g, int(train["eval_episodes"]), object_mass=train.get("object_mass"))
        file = pair_dirs[key] / "results.json"
        stored = json.loads(file.read_text()).get("pipeline") if file.is_file() else None
        if is_cached(stored, want):
            have[key] = stored
        else:
            todo[key] = want
    return have, todo


def _html_table(table: str) -> str:
    rows = "".join(f"<tr>{''.join(f'<td>{c.strip()}</td>' for c in r.strip('|').split('|'))}</tr>"
                   for r in table.splitlines() if r.startswith("|") and not r.startswith("|---"))
    return f"<table border='1'>{rows}</table>"


def _html(title: str, cmdline: str, table: str, png: Path, note: str,
          sections: list[tuple[str, str, str]] | None = None) -> str:
    """A self-contained page: the table, the figure inlined, then ``sections`` (heading, caption, markdown table)."""
    data = base64.b64encode(png.read_bytes()).decode()
    more = "".join(f"<h2>{h}</h2>" + (f"<p>{c}</p>" if c else "") + _html_table(t) for h, c, t in sections or [])
    return (f"<html><head><meta charset='utf-8'><title>{title}</title></head><body><h1>{title}</h1>"
            f"<p><code>{cmdline}</code></p><p>{note}</p>{_html_table(table)}"
            f"<img src='data:image/png;base64,{data}'/>{more}</body></html>")


def write_grid_report(out: Path, pairs: list[tuple[str, str]], results: dict[str, dict], budget: str, cmdline: str,
                      wall_s: float, failed: dict[str, str], note: str | None = None) -> None:
    """The grid's ``results.json`` (per-pair results under "<object>__<generator>"), ``grid.png``, ``grid.md/html``;
    ``note`` replaces the line on wall-clock time and failed runs (e.g. for a merged grid)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gpayn_policies.plots import comparison
    from gpayn_policies.results import (
        LAST_K,
        format_ci,
        pipeline_grid_section,
        pooled_comparison,
        pooled_table,
        reach_and_length_cells,
    )

    (out / "results.json").write_text(json.dumps(results, indent=1))
    objs = sorted({o for o, _ in pairs})
    gens = sorted({g for _, g in pairs})
    fig, axes = plt.subplots(len(objs), len(gens), figsize=(8.2 * len(gens), 3.8 * len(objs)), squeeze=False)
    for i, o in enumerate(objs):
        for j, g in enumerate(gens):
            key = f"{o}__{g}"
            if key in results:
                comparison(results[key], None, f"{o} / {g}", ax=axes[i][j])
            else:
                axes[i][j].set(xticks=[], yticks=[])
                axes[i][j].set_title(f"{o} / {g}", fontsize=10)
                axes[i][j].text(0.5, 0.5, "no results yet", ha="center", va="center", color="0.4",
                                transform=axes[i][j].transAxes)
    height = 3.8 * len(objs)
    fig.suptitle(f"success rate vs env steps, {budget} budget (mean across seeds, 95 % band)", y=1 - 0.15 / height)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.45 / height))  # keep the title clear of the first row's panel titles
    fig.savefig(out / "grid.png", dpi=90)
    plt.close(fig)
    lines = [f"| pair | method | seeds | final success | mean of last {LAST_K} | steps to reach demo success, per "
             "seed | mean successful grasp length |", "|---|---|---|---|---|---|---|"]
    for key, r in results.items():
        for name, m in r["methods"].items():
            s = m["summary"]
            if not s["seeds"]:
                lines.append(f"| {key} | {name} | 0 | | | | |")
                continue
            reach, length = reach_and_length_cells(s)
            lines.append(f"| {key} | {name} | {s['seeds']} | {format_ci(s, 'final_success')} | "
                         f"{format_ci(s, f'last{LAST_K}_success')} | {reach} | {length} |")
        dl = r.get("demo_mean_length")
        lines.append(f"| {key} | demo pipeline | | {r['demo_success']:.2f} | | | "
                     f"{'-' if dl is None else f'{dl:.0f}'} |")
    table = "\n".join(lines)
    pooled = pooled_comparison(results)
    sections = [x for x in (("Pooled over the grid's runs", "", pooled_table(pooled)) if pooled else None,
                            pipeline_grid_section(results)) if x]
    note = note or f"{len(results)} pairs; wall-clock {wall_s / 60:.1f} min; failed runs: {failed or 'none'}"
    md = (f"# Grid — {budget} budget\n\n`{cmdline}`\n\n{note}\n\n{table}\n\n![grid](grid.png)\n"
          + _md_sections(sections))
    (out / "grid.md").write_text(md)
    (out / "grid.html").write_text(_html(f"Grid — {budget} budget", cmdline, table, out / "grid.png", note, sections))
    print(table)
    for _, _, t in sections:
        print(t)


@cli_main()
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gpayn_policies.experiment", description=__doc__.splitlines()[0])
    ap.add_argument("--object", default="004_sugar_box",
                    help="YCB object, comma-separated objects, or all (each object x generator needs a config)")
    ap.add_argument("--generator", default="superquadric",
                    help="grasp generator: superquadric, vgn, a comma-separated list, or all")
    ap.add_argument("--methods", default="gpayn,sac,oerld,awac", help="comma-separated registered methods")
    ap.add_argument("--variant", action="append", default=[], metavar="LABEL=METHOD:key=value,...",
                    help="also run METHOD with these config fields, shown as LABEL (repeatable; for ablations), e.g. "
                         "gpayn_ln=gpayn:critic_layer_norm=true")
    ap.add_argument("--budget", default="cpu", help="cpu (reduced, 2 CPU cores) or paper (one GPU per run)")
    ap.add_argument("--seeds", default=None, help="comma-separated training seeds, e.g. 0,1,2 (default: the config's)")
    ap.add_argument("--out", type=Path, default=None,
                    help="output folder (default outputs/experiments/<pair>__<budget>, or grid__<budget> for a grid)")
    ap.add_argument("--parallel", type=int, default=None,
                    help="runs at a time on the local cluster (default: the budget's); ignored with --scheduler")
    ap.add_argument("--scheduler", default=None,
                    help="address of a running Dask scheduler (e.g. tcp://10.0.0.5:8786); default: a local cluster")
    ap.add_argument("--report-only", action="store_true",
                    help="train nothing: write the reports from the runs on disk so far (e.g. while a grid runs)")
    ap.add_argument("--steps", type=int, default=None, help="override the budget's env steps per run")
    ap.add_argument("--eval-every", type=int, default=None, help="override the budget's evaluation interval")
    ap.add_argument("--eval-episodes", type=int, default=None, help="override the budget's episodes per evaluation")
    ap.add_argument("--max-episode-steps", type=int, default=None,
                    help="override the budget's cap on training and evaluation episodes (not the demos')")
    ap.add_argument("--demo-episodes", type=int, default=None, help="override the budget's demo dataset size")
    a = ap.parse_args(argv)
    from gpayn_policies.methods import available

    pairs = _pairs(a.object, a.generator)
    exps = {f"{o}__{g}": load_experiment(o, g, a.budget) for o, g in pairs}
    methods = [m for m in a.methods.split(",") if m]
    variants = {label: (method, fields) for label, method, fields in map(parse_variant, a.variant)}
    bad = sorted((set(methods) | {m for m, _ in variants.values()}) - set(available()))
    if bad:
        raise GpaynError(f"unknown methods {bad}; valid choices: {', '.join(available())}")
    clash = sorted(set(variants) & set(available()))
    if clash:
        raise GpaynError(f"--variant labels {clash} are method names; pick other labels")
    labels = methods + [v for v in variants if v not in methods]
    first = next(iter(exps.values()))
    seeds = _seeds(a.seeds) if a.seeds is not None else [int(first.get("seed", 0))]
    for flag in (*TRAIN_OVERRIDES, "demo_episodes", "parallel"):
        if getattr(a, flag) is not None and getattr(a, flag) < 1:
            raise GpaynError(f"--{flag.replace('_', '-')} must be >= 1, got {getattr(a, flag)}")
    from gpayn_policies.grid import RunSpec, run_grid, start_client

    single = len(pairs) == 1
    out = a.out or Path("outputs/experiments") / (f"{pairs[0][0]}__{pairs[0][1]}__{a.budget}" if single
                                                  else f"grid__{a.budget}")
    pair_dirs = {f"{o}__{g}": out if single else out / f"{o}__{g}" for o, g in pairs}
    overrides = {k: getattr(a, k) for k in TRAIN_OVERRIDES if getattr(a, k) is not None}
    budgets, datasets, runs = {}, {}, []
    for o, g in pairs:
        key = f"{o}__{g}"
        b = exps[key]["budgets"][a.budget]
        b = budgets[key] = {**b, "train": {**b["train"], **overrides}}
        data_root = Path("datasets/local") / key
        datasets[key] = {"obj": o, "generator": g, "episodes": a.demo_episodes or b["demo_episodes"],
                         "processes": b.get("workers", 1), "seed": int(exps[key].get("seed", 0)),
                         "root": str(data_root), "clip": b["train"].get("obs") == "vision"}
        for seed in seeds:
            for label in labels:
                method, fields = variants.get(label, (label, {}))
                spec = RunSpec(o, g, label, seed, {})
                folder = spec.folder(pair_dirs)
                runs.append(RunSpec(o, g, label, seed, train_config(b, method, o, g, seed, a.budget, folder,
                                                                    data_root, fields)))
    have, todo = pair_pipelines(pairs, budgets, pair_dirs)
    gpu = a.budget == "paper"
    slots = a.parallel or max(b.get("parallel_methods", 1) for b in budgets.values())
    t0 = time.time()
    if a.report_only:
        from gpayn_policies.grid import GridOutcome, dataset_summary

        outcome = GridOutcome(datasets={k: dataset_summary(Path(v["root"])) for k, v in datasets.items()
                                        if is_dataset(v["root"])})
    else:
        try:
            client = start_client(a.scheduler, slots, gpu)
        except (OSError, TimeoutError) as exc:  # e.g. no scheduler at --scheduler
            raise GpaynError(str(exc)) from None
        where = a.scheduler or f"a local Dask cluster on 127.0.0.1 with {slots} worker process{'es' * (slots > 1)}"
        print(f"{len(runs)} runs ({', '.join(labels)} x seeds {seeds} x {len(pairs)} pair{'s' * (len(pairs) > 1)}) "
              f"on {where}", flush=True)
        try:
            outcome = run_grid(client, runs, datasets, pair_dirs, gpu, progress=lambda m: print(m, flush=True),
                               pipelines=todo)
        finally:
            cluster = getattr(client, "cluster", None)
            client.close()
            if cluster is not None and not a.scheduler:
                cluster.close()
    wall = time.time() - t0
    cmdline = "python -m gpayn_policies.experiment " + " ".join(argv if argv is not None else sys.argv[1:])
    failed = {f"{s.pair}/{s.label}/seed{s.seed}": err for s, err in outcome.failed.items()}
    results = {}
    for o, g in pairs:
        key = f"{o}__{g}"
        if key not in outcome.datasets:
            print(f"{key}: no demo dataset yet", file=sys.stderr)
            continue
        if "error" in outcome.datasets[key]:
            print(f"{key}: demo collection failed: {outcome.datasets[key]['error']}", file=sys.stderr)
            continue
        pipeline = have.get(key) or outcome.pipelines.get(key)
        if pipeline is None and a.report_only:  # the runs are on disk already; the pipeline takes ~1 min
            from gpayn_policies.pipeline_eval import run_pipeline

            pipeline = run_pipeline(todo[key])
        if pipeline is not None and "error" in pipeline:
            failed[f"{key}/pipeline"] = pipeline["error"]
            pipeline = None
        if pipeline is not None:
            from gpayn_policies.results import describe_pipeline

            print(f"{key}: demo pipeline on the evaluation states {describe_pipeline(pipeline)}"
                  + (" (stored)" if key in have else ""))
        results[key] = write_pair_report(pair_dirs[key], o, g, labels, seeds, a.budget, outcome.datasets[key],
                                         cmdline, wall, {k: v for k, v in failed.items() if k.startswith(key)},
                                         pipeline)
    if not single:
        write_grid_report(out, pairs, results, a.budget, cmdline, wall, failed)
    for name, err in failed.items():
        print(f"failed: {name}: {err}", file=sys.stderr)
    print(f"wrote {out} ({wall / 60:.1f} min)")
    return 0 if not failed else 1


if __name__ == "__main__":
    sys.exit(main())
