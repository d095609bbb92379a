"""Training throughput of the CPU-budget G-PAYN configuration, and what learning costs on top of the env.

1. trains G-PAYN (state obs, 2x256, batch 256, 1 update / 10 steps, buffer 200k, episode cap 1000) for ``--steps``
   env steps through the real training loop, recording every action batch it sends to the envs;
2. replays the same env steps and resets (same seeds, same actions) in a plain env loop without learning, timing
   resets (and the grasp generator inside them), steps and the IK;
3. optionally (``--baseline PATH``: a git worktree of an older commit) runs that commit's training CLI on the same
   config and dataset, one after the other on the same machine.

Prints env steps/s, the time breakdown and, last, ``ratio X.XX`` = training wall time (without the periodic
evaluation, reported apart) / wall time of the replay. Run:

    .venv/bin/python benchmarks/train_throughput.py --steps 10000 [--baseline /tmp/gpayn_796fadf]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
CPU_BUDGET = ["--obs", "state", "--hidden", "256,256", "--batch-size", "256", "--buffer-size", "200000",
              "--budget", "cpu"]  # + the episode cap, 1000 unless --episode-cap
OURS_ONLY = ["--precision", "auto"]  # the CPU budget's setting (configs/experiments); the old CLI has no such flag


def ensure_dataset(root: Path, episodes: int, code: Path = REPO) -> None:
    """Collect the benchmark's demos with the code at ``code`` (each commit reads its own dataset format)."""
    if (root / "meta/info.json").is_file():
        return
    cmd = [sys.executable, "-m", "gpayn_data.collect", "--repo", "local/bench_sugar", "--root", str(root),
           "--generator", "superquadric", "--episodes", str(episodes), "--workers", "2"]
    subprocess.run(cmd, check=True, cwd=code, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def train_args(root: Path, out: Path, steps: int, eval_every: int, eval_episodes: int, cap: int = 1000) -> list[str]:
    return ["--method", "gpayn", "--dataset", "local/bench_sugar", "--dataset-root", str(root), "--steps", str(steps),
            "--eval-every", str(eval_every), "--eval-episodes", str(eval_episodes), "--output", str(out),
            "--generator", "superquadric", *CPU_BUDGET, "--max-episode-steps", str(cap)]


def run_ours(root: Path, out: Path, args: argparse.Namespace, fast_resets: bool = True
             ) -> tuple[dict, list[np.ndarray], float]:
    from gpayn_policies.train import build_config
    from gpayn_policies.trainer import train

    argv = train_args(root, out, args.steps, args.eval_every, args.eval_episodes, args.episode_cap)
    cfg = build_config(argv + OURS_ONLY)
    cfg.env_processes = True if args.env_processes else None
    cfg.fast_resets = fast_resets and not args.no_fast_resets
    actions: list[np.ndarray] = []
    t0 = time.perf_counter()
    train(cfg, on_step=actions.append)
    wall = time.perf_counter() - t0
    rows = [json.loads(x) for x in (out / "metrics.jsonl").read_text().splitlines()]
    return rows[-1], actions, wall


def replay(actions: list[np.ndarray], args: argparse.Namespace, seed: int = 0) -> dict:
    """The training run's env steps without learning: same episode seeds, same actions, same auto-resets."""
    from envs import ICubGraspEnv

    env = ICubGraspEnv(object="004_sugar_box", grasp_generator="superquadric", obs_mode="state",
                       max_episode_steps=args.episode_cap)
    ik = env.ik
    stats = getattr(ik, "stats", None)
    if stats is not None and hasattr(ik, "reset_stats"):
        ik.reset_stats()
    t_reset = t_grasp = t_step = 0.0
    resets = 0
    step = 0
    tic = time.perf_counter()
    env.reset(seed=seed * 1_000_003)
    t_reset += time.perf_counter() - tic
    t0 = time.perf_counter()
    for batch in actions:
        tic = time.perf_counter()
        _, _, term, trunc, _ = env.step(batch[0])
        t_step += time.perf_counter() - tic
        step += 1
        cut = step % args.eval_every == 0 and step < args.steps  # the loop restarts episodes after a checkpoint
        if term or trunc or cut:
            tic = time.perf_counter()
            _, info = env.reset(seed=seed * 1_000_003 + step) if cut else env.reset()
            t_reset += time.perf_counter() - tic
            t_grasp += info["grasp_time_s"]
            resets += 1
    wall = time.perf_counter() - t0
    out = {"wall_s": wall, "steps": step, "resets": resets, "reset_s": t_reset, "grasp_generator_s": t_grasp,
           "step_s": t_step}
    if stats is not None:
        out["ik"] = stats.as_dict()
    env.close()
    return out


def run_baseline(path: Path, root: Path, out: Path, args: argparse.Namespace) -> tuple[dict, float]:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}  # its best documented setting (torch's default threads: ~10x worse)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "gpayn_policies.train",
                    *train_args(root, out, args.steps, args.eval_every, args.eval_episodes, args.episode_cap)],
                   cwd=path, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    rows = [json.loads(x) for x in (out / "metrics.jsonl").read_text().splitlines()]
    return rows[-1], wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=10_000)
    ap.add_argument("--eval-every", type=int, default=10_000)
    ap.add_argument("--eval-episodes", type=int, default=10)
    ap.add_argument("--demo-episodes", type=int, default=20)
    ap.add_argument("--dataset-root", type=Path, default=REPO / "datasets/local/bench_sugar")
    ap.add_argument("--baseline", type=Path, default=None, help="worktree of an older commit to run side by side")
    ap.add_argument("--env-processes", action="store_true", help="step the training env in a worker process")
    ap.add_argument("--episode-cap", type=int, default=1000,
                    help="episode cap (1000: the CPU budget's; ~100 gives a trained policy's reset rate)")
    ap.add_argument("--no-fast-resets", action="store_true", help="train without prefetched/remembered resets")
    ap.add_argument("--compare-fast-resets", action="store_true",
                    help="also train without prefetched/remembered resets, right after, and print both")
    args = ap.parse_args()
    ensure_dataset(args.dataset_root, args.demo_episodes)
    base_root = None
    if args.baseline:  # the same demos (same seeds), written in the baseline's own dataset format
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=args.baseline, capture_output=True,
                                text=True, check=True).stdout.strip()
        base_root = args.dataset_root.with_name(f"{args.dataset_root.name}__{commit}")
        ensure_dataset(base_root, args.demo_episodes, code=args.baseline)
    with tempfile.TemporaryDirectory() as tmp:
        row, actions, wall = run_ours(args.dataset_root, Path(tmp) / "ours", args)
        rep = replay(actions, args)
        base = run_baseline(args.baseline, base_root, Path(tmp) / "base", args) if args.baseline else None
        slow = run_ours(args.dataset_root, Path(tmp) / "slow", args, fast_resets=False) \
            if args.compare_fast_resets else None

    t = {k.removeprefix("time_").removesuffix("_s"): v for k, v in row.items() if k.startswith("time_")}
    train_wall = row["wall_s"]
    where = "a worker process" if args.env_processes else "the learner's process"
    fast = "off" if args.no_fast_resets else "on (training resets prefetched, evaluation resets remembered)"
    print(f"G-PAYN CPU budget, {args.steps} env steps, the env in {where}, evaluation in 2 processes, "
          f"fast resets {fast}")
    print(f"ours: {row['steps_per_s']:.0f} env steps/s (the loop's own figure, earlier evaluations included), "
          f"{args.steps / (train_wall - t.get('eval', 0.0)):.0f} without any evaluation; {row['updates']} updates; "
          f"process wall {wall:.1f} s (incl. start-up)")
    print("  loop time: " + ", ".join(f"{k} {v:.1f} s" for k, v in t.items())
          + "\n  (update: sampling and handing rounds to the learner; env_wait: the env step as the loop sees it; "
          "learner_busy: the learner computing, beside the loop)")
    per_reset = rep["reset_s"] / max(rep["resets"], 1)
    print(f"replay without learning: {rep['steps']} steps in {rep['wall_s']:.1f} s = {rep['steps'] / rep['wall_s']:.0f}"
          f" steps/s; resets {rep['resets']} taking {rep['reset_s']:.1f} s ({per_reset:.3f}"
          f" s each, grasp generator {rep['grasp_generator_s']:.1f} s), env steps {rep['step_s']:.1f} s "
          f"({1e3 * rep['step_s'] / rep['steps']:.2f} ms each)")
    if "ik" in rep:
        ik = rep["ik"]
        print(f"  IK: {ik['solves']} per-step solves, {1e3 * ik['seconds'] / max(ik['solves'], 1):.2f} ms each, QP "
              f"fallback rate {100 * ik['fallback_rate']:.1f} % ({ik['qp_iterations']} QP iterations), "
              f"{ik['failures']} failures; {ik['resets']} reset solves")
    if base is not None:
        brow, bwall = base
        print(f"baseline {args.baseline}: {brow['steps_per_s']:.0f} env steps/s (its loop's figure), process wall "
              f"{bwall:.1f} s; speed-up {row['steps_per_s'] / brow['steps_per_s']:.2f}x")
    if slow is not None:
        srow = slow[0]
        st = srow.get("time_eval_s", 0.0)
        print(f"without fast resets (same run after): {srow['steps_per_s']:.0f} env steps/s, "
              f"{args.steps / (srow['wall_s'] - st):.0f} without evaluation, evaluation {st:.1f} s; fast resets "
              f"speed-up {row['steps_per_s'] / srow['steps_per_s']:.2f}x, evaluation {t.get('eval', 0.0):.1f} s")
    print(f"ratio {(train_wall - t.get('eval', 0.0)) / rep['wall_s']:.2f}")


if __name__ == "__main__":
    main()
