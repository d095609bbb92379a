"""``python -m gpayn_policies.grid_merge``: one grid report from pair folders finished in different sittings.

A CPU-budget grid is ~25 h of CPU here, so its pairs finish in different sessions (or on different machines) and
land as separate ``docs/results/<object>__<generator>...`` folders. This command reads each folder's
``results.json`` (the per-pair schema of ``gpayn_policies.results``) and writes the same ``grid.png``,
``grid.md`` / ``grid.html`` and keyed ``results.json`` that ``experiment --object all`` writes, plus a
``sources.md`` naming the folder each pair came from. It trains nothing and reads no run folders; a pair's demo
pipeline on its evaluation states (``"pipeline"``, ``gpayn_policies.pipeline_eval``) comes along with its results.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from envs.errors import GpaynError, cli_main

OUTPUTS = ("results.json", "grid.png", "grid.md", "grid.html", "sources.md")


def pair_key(folder: Path, objects: set[str], generators: set[str]) -> str:
    """``<object>__<generator>`` from a folder named ``<object>__<generator>[__anything]``."""
    parts = folder.name.split("__")
    if len(parts) < 2 or parts[0] not in objects or parts[1] not in generators:
        raise GpaynError(f"{folder}: the folder name must start with <object>__<generator> (objects: "
                         f"{', '.join(sorted(objects))}; generators: {', '.join(sorted(generators))}); "
                         "or give KEY=FOLDER")
    return f"{parts[0]}__{parts[1]}"


def load_pairs(specs: list[str], configured: list[tuple[str, str]], methods: list[str] | None = None,
               ) -> tuple[dict[str, dict], dict[str, Path], str]:
    """Each ``FOLDER`` or ``KEY=FOLDER``'s results (restricted to ``methods`` when given), its source folder, and the
    budget they share; refuses a missing file, a pair given twice, mixed budgets or a missing method. Folder names
    are read against the ``configured`` pairs' objects and generators."""
    objects, generators = {o for o, _ in configured}, {g for _, g in configured}
    results, sources = {}, {}
    for spec in specs:
        key, sep, path = spec.partition("=")
        folder = Path(path if sep else key)
        key = key if sep else pair_key(folder, objects, generators)
        file = folder / "results.json"
        if not file.is_file():
            raise GpaynError(f"{file}: no such file (run `experiment` for that pair first)")
        if key in results:
            raise GpaynError(f"pair {key} given twice: {sources[key]} and {folder}")
        r = json.loads(file.read_text())
        if methods is not None:
            absent = [m for m in methods if m not in r["methods"]]
            if absent:
                raise GpaynError(f"{file}: no results for {', '.join(absent)} (it has {', '.join(r['methods'])})")
            r = {**r, "methods": {m: r["methods"][m] for m in methods}}
        results[key], sources[key] = r, folder
    budgets = {k: r.get("budget") for k, r in results.items()}
    if len(set(budgets.values())) > 1:
        raise GpaynError(f"the pairs were run with different budgets: {budgets}")
    return results, sources, next(iter(budgets.values()))


def _pipeline_cell(results: dict) -> str:
    """``15/20, mujoco 4.2.0``, or ``-`` for a pair whose pipeline has not been run on its evaluation states."""
    p = results.get("pipeline")
    if p is None:
        return "- (`python -m gpayn_policies.pipeline_eval ... --out FOLDER`)"
    return f"{sum(p['states'])}/{len(p['states'])}, mujoco {p.get('software', {}).get('mujoco', '?')}"


@cli_main()
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gpayn_policies.grid_merge", description=__doc__.splitlines()[0])
    ap.add_argument("pairs", nargs="+", metavar="FOLDER|KEY=FOLDER",
                    help="pair folders holding results.json; KEY (<object>__<generator>) is read from the folder "
                         "name unless given")
    ap.add_argument("--out", type=Path, required=True, help="folder for the grid report")
    ap.add_argument("--methods", default=None,
                    help="comma-separated methods to show (default: each pair's own); every pair must have them")
    ap.add_argument("--force", action="store_true", help="overwrite an existing grid report in --out")
    a = ap.parse_args(argv)
    from gpayn_policies.experiment import configured_pairs, write_grid_report

    methods = [m for m in a.methods.split(",") if m] if a.methods else None
    # the figure lays out every configured pair (Fig. 5's 5 x 2), so a partial grid shows what is still missing
    pairs = configured_pairs()
    results, sources, budget = load_pairs(a.pairs, pairs, methods)
    existing = [n for n in OUTPUTS if (a.out / n).exists()]
    if existing and not a.force:
        raise GpaynError(f"{a.out} already holds {', '.join(existing)}; pass --force to overwrite")
    a.out.mkdir(parents=True, exist_ok=True)
    missing = [f"{o}__{g}" for o, g in pairs if f"{o}__{g}" not in results]
    cmdline = "python -m gpayn_policies.grid_merge " + " ".join(argv if argv is not None else sys.argv[1:])
    write_grid_report(a.out, pairs, results, budget, cmdline, wall_s=0.0, failed={},
                      note=f"{len(results)} of {len(pairs)} pairs, merged from separate runs (sources.md)"
                           + (f"; no results yet: {', '.join(missing)}" if missing else ""))
    rows = "\n".join(f"| {k} | `{sources[k]}` | {', '.join(results[k]['methods'])} | {_pipeline_cell(results[k])} |"
                     for k in results)
    (a.out / "sources.md").write_text("# Where each pair's results come from\n\n| pair | folder | methods | demo "
                                      f"pipeline on the evaluation states |\n|---|---|---|---|\n{rows}\n")
    print(f"wrote {a.out} ({len(results)} of {len(pairs)} pairs, {budget} budget; missing: {len(missing)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
