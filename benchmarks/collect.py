"""Collection throughput (frames/s) of ``python -m gpayn_data.collect``: state-only vs head-camera video, 1 vs N
workers, per grasp generator.

Every config is a fresh CLI run (its own process, like a user's) into a temporary dataset. Two rates are reported:
``collect fps`` is what the CLI itself prints (env stepping, writing, finalizing and, with workers, the shard
merge) and ``wall fps`` also counts process start-up and imports. Image runs default to fewer episodes
(``--image-episodes``) because on a machine without a GPU MuJoCo renders through llvmpipe at a few frames/s.

    MUJOCO_GL=egl .venv/bin/python benchmarks/collect.py                          # all configs, 6 / 2 episodes
    .venv/bin/python benchmarks/collect.py --generators true_pose --modes state --episodes 24
    .venv/bin/python benchmarks/collect.py --workers 1,2,4 --image-episodes 4
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

RUN_LINE = re.compile(r"this run: (\d+) frames in ([\d.]+) s")


@dataclass
class Result:
    generator: str
    images: bool
    workers: int
    episodes: int
    successes: int
    frames: int
    collect_s: float
    wall_s: float


def run_config(generator: str, images: bool, workers: int, episodes: int, scratch: Path) -> Result:
    from gpayn_data.metadata import episodes as episode_table

    name = f"{generator}_{'img' if images else 'state'}_w{workers}"
    root = scratch / name
    if root.exists():  # a dataset left by an earlier --keep run; collect would refuse to overwrite it
        shutil.rmtree(root)
    cmd = [sys.executable, "-m", "gpayn_data.collect", "--repo", f"bench/{name}", "--root", str(root),
           "--generator", generator, "--episodes", str(episodes), "--workers", str(workers)]
    if images:
        cmd.append("--images")
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    match = RUN_LINE.search(proc.stdout)
    if proc.returncode != 0 or match is None:
        raise RuntimeError(f"{name}: collect exited {proc.returncode}\n{proc.stderr[-2000:]}")
    table = episode_table(root=root)
    return Result(generator, images, workers, len(table), int(table["success"].sum()), int(match[1]),
                  float(match[2]), wall)


def print_table(results: list[Result]) -> None:
    head = (f"{'generator':<13} {'images':<6} {'workers':>7} {'episodes':>8} {'success':>7} {'frames':>7} "
            f"{'collect s':>9} {'collect fps':>11} {'wall s':>7} {'wall fps':>8}")
    print(head)
    print("-" * len(head))
    for r in results:
        print(f"{r.generator:<13} {'yes' if r.images else 'no':<6} {r.workers:>7} {r.episodes:>8} "
              f"{r.successes:>7} {r.frames:>7} {r.collect_s:>9.1f} {r.frames / r.collect_s:>11.1f} "
              f"{r.wall_s:>7.1f} {r.frames / r.wall_s:>8.1f}")


def main() -> None:
    from envs.grasping import available_generators

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=6, help="episodes per state-only config (default 6)")
    ap.add_argument("--image-episodes", type=int, default=2, help="episodes per image config (default 2)")
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts (default 1,2)")
    ap.add_argument("--generators", default="true_pose,superquadric",
                    help="comma-separated grasp generators; unavailable ones are skipped")
    ap.add_argument("--modes", default="state,images", help="state (no rendering) and/or images (head-camera video)")
    ap.add_argument("--keep", type=Path, default=None, help="keep the datasets in this directory")
    args = ap.parse_args()

    have = available_generators()
    generators = [g for g in args.generators.split(",") if g]
    for g in generators:
        if g not in have:
            print(f"skipping generator {g!r} (available: {', '.join(have)})")
    generators = [g for g in generators if g in have]
    workers = [int(w) for w in args.workers.split(",") if w]
    modes = [m == "images" for m in ("state", "images") if m in args.modes.split(",")]
    print(f"{os.cpu_count()} CPUs, MUJOCO_GL={os.environ.get('MUJOCO_GL', 'egl')}")
    results = []
    with tempfile.TemporaryDirectory(prefix="gpayn_bench_") as tmp:
        scratch = args.keep or Path(tmp)
        scratch.mkdir(parents=True, exist_ok=True)
        for g in generators:
            for images in modes:
                for w in workers:
                    n = args.image_episodes if images else args.episodes
                    r = run_config(g, images, w, n, scratch)
                    print(f"  {g} images={images} workers={w}: {r.frames} frames, {r.frames / r.collect_s:.1f} fps",
                          flush=True)
                    results.append(r)
    print_table(results)


if __name__ == "__main__":
    main()
