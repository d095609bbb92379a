"""Vision-mode env steps/s vs the number of env processes, with CLIP batched across them on the training device.

Each env process renders its head camera and returns the image (``encode_clip=False``); the main process encodes all
images of a vector step in one CLIP forward and stacks Flare (``gpayn_policies.policy_obs``), exactly as training
does. Also prints CLIP's images/s per batch size on the device. Run:

    MUJOCO_GL=egl .venv/bin/python benchmarks/vision_step.py --envs 1,2,4 --steps 40 [--device cuda]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco
os.environ.setdefault("HF_HUB_OFFLINE", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from envs.make import vector_env  # noqa: E402
from envs.observation import observation_spec  # noqa: E402
from envs.perception.clip_flare import ClipEncoder  # noqa: E402
from gpayn_policies.policy_obs import PolicyObservation  # noqa: E402


def clip_rate(encoder: ClipEncoder, batch: int, repeats: int) -> float:
    images = np.random.default_rng(0).integers(0, 255, (batch, 480, 640, 3), dtype=np.uint8)
    encoder.encode(images)  # warm-up
    if encoder.device.type == "cuda":
        torch.cuda.synchronize()
    t0 = time.perf_counter()
    for _ in range(repeats):
        encoder.encode(images)
    if encoder.device.type == "cuda":
        torch.cuda.synchronize()
    return batch * repeats / (time.perf_counter() - t0)


def vector_rate(encoder: ClipEncoder, n_envs: int, steps: int) -> tuple[float, float, float]:
    """(env steps/s over all envs, share of time in CLIP, share waiting for the env processes)."""
    envs = vector_env("gpayn/ICubGrasp-v0", n_envs, processes=n_envs > 1, autoreset=True, obs_mode="vision",
                      grasp_generator="true_pose", encode_clip=False)
    conv = PolicyObservation(observation_spec("vision"), encoder)
    raw, _ = envs.reset(seed=list(range(n_envs)))
    conv.reset(raw)
    rng = np.random.default_rng(0)
    t_clip = t_env = 0.0
    t0 = time.perf_counter()
    for _ in range(steps):
        tic = time.perf_counter()
        raw, _, term, trunc, info = envs.step(rng.uniform(-0.3, 0.3, (n_envs, 15)).astype(np.float32))
        tac = time.perf_counter()
        conv.step(raw, term | trunc, info.get("final_obs"))
        t_env += tac - tic
        t_clip += time.perf_counter() - tac
    wall = time.perf_counter() - t0
    envs.close()
    return n_envs * steps / wall, t_clip / wall, t_env / wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", default="1,2,4", help="env process counts to try")
    ap.add_argument("--steps", type=int, default=40, help="vector steps per setting")
    ap.add_argument("--batches", default="1,4,8,16", help="CLIP batch sizes to time")
    ap.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    ap.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's)")
    args = ap.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    encoder = ClipEncoder(device=args.device)
    print(f"CLIP {encoder.source} on {args.device}, torch threads {torch.get_num_threads()}, {os.cpu_count()} cores")
    for b in (int(x) for x in args.batches.split(",")):
        print(f"  CLIP batch {b:3d}: {clip_rate(encoder, b, max(1, 16 // b)):7.1f} images/s")
    for n in (int(x) for x in args.envs.split(",")):
        rate, clip_share, env_share = vector_rate(encoder, n, args.steps)
        print(f"  {n} env(s): {rate:6.1f} vision env steps/s (CLIP {100 * clip_share:.0f} % of the time, waiting for "
              f"render + physics {100 * env_share:.0f} %)")


if __name__ == "__main__":
    main()
