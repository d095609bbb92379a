"""Two training runs started by hand on the same machine: env steps/s of each vs a single run (default threads).

Starts the CPU-budget G-PAYN training CLI once alone, then twice at the same time (different output folders, the
default thread settings a user gets), and prints each run's env steps/s and the share of the single run's rate it
keeps. Run: ``.venv/bin/python benchmarks/concurrent_runs.py --steps 4000``
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))
from train_throughput import ensure_dataset, train_args  # noqa: E402


def launch(root: Path, out: Path, steps: int, baseline: Path | None) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "gpayn_policies.train", *train_args(root, out, steps, steps, 4)]
    return subprocess.Popen(cmd, cwd=baseline or REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def rate(out: Path) -> float:
    row = json.loads((out / "metrics.jsonl").read_text().splitlines()[-1])
    return float(row["steps_per_s"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--dataset-root", type=Path, default=REPO / "datasets/local/bench_sugar")
    ap.add_argument("--baseline", type=Path, default=None, help="run an older commit's CLI (worktree) instead")
    args = ap.parse_args()
    ensure_dataset(args.dataset_root, 20)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        launch(args.dataset_root, tmp / "single", args.steps, args.baseline).wait()
        single = rate(tmp / "single")
        print(f"single run: {single:.0f} env steps/s ({time.perf_counter() - t0:.0f} s)")
        procs = [launch(args.dataset_root, tmp / f"pair{i}", args.steps, args.baseline) for i in range(2)]
        for p in procs:
            p.wait()
        pair = [rate(tmp / f"pair{i}") for i in range(2)]
    print(f"two runs at once: {pair[0]:.0f} and {pair[1]:.0f} env steps/s; each keeps "
          f"{100 * min(pair) / single:.0f} % and {100 * max(pair) / single:.0f} % of the single run's rate")


if __name__ == "__main__":
    main()
