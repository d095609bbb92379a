"""GPU check of the paper's vision path: CLIP + learner on CUDA, 8 env processes, a few thousand G-PAYN steps.

Collects a small ``--clip`` demo dataset (8 workers), trains G-PAYN in vision mode at the paper's network size on
``cuda`` with 8 env processes, and prints env steps/s, updates/s and peak GPU memory. Prepared for a machine with a
GPU (the project's development machines have none); run it as

    MUJOCO_GL=egl python benchmarks/gpu_vision_check.py --steps 3000

Exit code 0 when the run finished and checkpointed, 2 when no CUDA device is available.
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

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("HF_HUB_OFFLINE", "1")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--envs", type=int, default=8)
    ap.add_argument("--demo-episodes", type=int, default=8)
    ap.add_argument("--hidden", default="1024,1024")
    args = ap.parse_args()
    import torch

    if not torch.cuda.is_available():
        print("error: no CUDA device; this check needs a GPU", file=sys.stderr)
        return 2
    print(f"device {torch.cuda.get_device_name(0)}, torch {torch.__version__}, {os.cpu_count()} cores")
    repo = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "clip_demos"
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "gpayn_data.collect", "--repo", "local/gpu_check", "--root", str(root),
                        "--generator", "superquadric", "--episodes", str(args.demo_episodes), "--clip",
                        "--workers", str(args.envs), "--max-episode-steps", "300"], check=True, cwd=repo)
        print(f"collected {args.demo_episodes} CLIP demos in {time.perf_counter() - t0:.0f} s")
        from gpayn_policies.train import build_config
        from gpayn_policies.trainer import train

        out = Path(tmp) / "run"
        cfg = build_config(["--method", "gpayn", "--obs", "vision", "--device", "cuda", "--dataset", "local/gpu_check",
                            "--dataset-root", str(root), "--num-envs", str(args.envs), "--steps", str(args.steps),
                            "--eval-every", str(args.steps), "--eval-episodes", "8", "--eval-envs", "8",
                            "--hidden", args.hidden, "--output", str(out), "--budget", "custom"])
        torch.cuda.reset_peak_memory_stats()
        t0 = time.perf_counter()
        train(cfg)
        wall = time.perf_counter() - t0
        row = json.loads((out / "metrics.jsonl").read_text().splitlines()[-1])
    print(f"vision G-PAYN on cuda, {args.envs} envs: {row['steps_per_s']:.0f} env steps/s (before evaluation), "
          f"{row['updates'] / max(row.get('time_update_s', 1e-9), 1e-9):.0f} updates/s in the update phase, "
          f"wall {wall:.0f} s, eval success {row['success_rate']:.2f}")
    print("loop time: " + ", ".join(f"{k[5:-2]} {v:.1f} s" for k, v in row.items() if k.startswith("time_")))
    print(f"peak GPU memory {torch.cuda.max_memory_allocated() / 2**30:.2f} GiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
