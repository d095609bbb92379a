"""Dataset -> replay buffer load time: ours (column-wise parquet) vs LeRobot's ``ReplayBuffer.from_lerobot_dataset``.

Both load the same dataset onto the CPU; the script checks that both give the same states, actions and rewards.
Run: python benchmarks/buffer_load.py --root datasets/local/icub_sugar [--repo local/icub_sugar]
(without --root it first collects a small true-pose dataset into a temporary folder).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import torch

os.environ.setdefault("HF_HUB_OFFLINE", "1")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, default=None)
    ap.add_argument("--repo", default="local/bench")
    ap.add_argument("--episodes", type=int, default=8, help="episodes to collect when --root is not given")
    args = ap.parse_args()
    if args.root is None:
        from gpayn_data.collect import main as collect

        args.root = Path(tempfile.mkdtemp()) / "bench"
        collect(["--repo", args.repo, "--root", str(args.root), "--generator", "true_pose",
                 "--episodes", str(args.episodes)])
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.rl.buffer import ReplayBuffer as LeRobotReplayBuffer

    from gpayn_data import features as F
    from gpayn_policies.buffer import ReplayBuffer
    from gpayn_policies.dataset_buffer import fill_buffer, load_transitions

    t = time.perf_counter()
    demos = load_transitions(args.root, mode="state")
    buf = ReplayBuffer(len(demos), demos.obs.shape[1], demos.action.shape[1])
    fill_buffer(buf, demos)
    ours = time.perf_counter() - t

    t = time.perf_counter()
    ds = LeRobotDataset(args.repo, root=args.root, video_backend="pyav")
    theirs_buf = LeRobotReplayBuffer.from_lerobot_dataset(ds, device="cpu", state_keys=[F.STATE, F.ENV_STATE],
                                                            use_drq=False)
    theirs = time.perf_counter() - t

    n = len(demos)
    theirs_obs = torch.cat([theirs_buf.states[F.STATE][:n], theirs_buf.states[F.ENV_STATE][:n]], dim=1)
    same = (torch.allclose(theirs_obs, buf.obs[:n])
            and torch.allclose(theirs_buf.actions[:n], buf.action[:n])
            and torch.allclose(theirs_buf.rewards[:n], buf.reward[:n]))
    print(f"dataset: {args.root} ({n} transitions)")
    print(f"ours   : {ours:.3f} s  ({n / ours:,.0f} transitions/s)")
    print(f"LeRobot: {theirs:.3f} s  ({n / theirs:,.0f} transitions/s)  same states/actions/rewards: {same}")
    print(f"speed-up {theirs / ours:.1f}x")


if __name__ == "__main__":
    main()
