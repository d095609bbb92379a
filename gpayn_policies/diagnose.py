"""``python -m gpayn_policies.diagnose CHECKPOINT ...``: where a policy drives the hand, and why its episodes end.

The Cartesian action is a *delta* added to a target pose that accumulates, so a small constant bias in the arm
actions drifts the hand steadily until the IK can no longer follow (cause ``ik_failure``). The demonstrations hold
the arm still on most steps (exactly zero arm action while the fingers close), which a tanh-Gaussian actor has no
particular reason to reproduce. This tool measures that: per checkpoint, deterministic episodes in one env, the
outcome of each, how far the target moved (position [m], yaw/pitch/roll [rad]) and the mean |action| per dimension
next to the demonstrations' (``--dataset``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

from envs.errors import GpaynError, cli_main

ARM_DIMS = 6


def policy_episodes(checkpoint: Path, episodes: int, seed: int) -> list[dict]:
    """Deterministic episodes of ``checkpoint``: outcome, length, target drift and the actions taken."""
    from envs import ICubGraspEnv
    from envs.observation import observation_spec
    from gpayn_policies.checkpoint import from_pretrained

    agent, config = from_pretrained(checkpoint)
    train_cfg = json.loads((Path(checkpoint) / "train_config.json").read_text())
    mode = config.get("obs_mode", "state")
    if mode not in ("state", "proprio"):
        raise GpaynError("diagnose runs state or proprio observation policies only")
    spec = observation_spec(mode)
    env = ICubGraspEnv(object=train_cfg["object"], grasp_generator=train_cfg["generator"], obs_mode=mode,
                       max_episode_steps=train_cfg.get("max_episode_steps", 2000),
                       reward=train_cfg.get("reward", "paper"), rotation=train_cfg.get("rotation", True))
    out = []
    try:
        for k in range(episodes):
            obs, _ = env.reset(seed=seed + k)
            pos0, ypr0 = env.target_pose()
            actions, info, done, t = [], {}, False, 0
            while not done:
                flat = torch.as_tensor(spec.flatten({key: v[None] for key, v in obs.items()}))
                action = agent.act(flat, deterministic=True, actor=agent.policy_actor)[0].numpy()
                actions.append(action)
                obs, _, term, trunc, info = env.step(action)
                done, t = term or trunc, t + 1
            pos, ypr = env.target_pose()
            out.append({"seed": seed + k, "cause": info.get("cause"), "length": t,
                        "drift_m": np.round(pos - pos0, 3).tolist(), "drift_rad": np.round(ypr - ypr0, 2).tolist(),
                        "mean_abs_action": np.abs(np.asarray(actions)).mean(0)})
    finally:
        env.close()
    return out


def demo_action_profile(root: Path) -> tuple[np.ndarray, float]:
    """(mean |action| per dim, share of frames with an exactly zero arm action) of a dataset's demonstrations."""
    from gpayn_data.transitions import read_actions

    actions = read_actions(root)
    still = float((np.abs(actions[:, :ARM_DIMS]).max(1) == 0).mean())
    return np.abs(actions).mean(0), still


def _fmt(values: np.ndarray) -> list[float]:
    return [round(float(v), 2) for v in values]


@cli_main()
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gpayn_policies.diagnose", description=__doc__.splitlines()[0])
    ap.add_argument("checkpoints", nargs="+", type=Path, help="checkpoint folders (state-observation policies)")
    ap.add_argument("--episodes", type=int, default=3, help="deterministic episodes per checkpoint (default 3)")
    ap.add_argument("--seed", type=int, default=900_000, help="seed of the first episode (default 900000)")
    ap.add_argument("--dataset", type=Path, default=None, help="dataset folder to compare the actions with")
    ap.add_argument("--json", type=Path, default=None, help="also write the per-episode figures to this file")
    a = ap.parse_args(argv)
    for ckpt in a.checkpoints:
        if not (ckpt / "model.safetensors").is_file():
            raise GpaynError(f"{ckpt} is not a checkpoint folder (no model.safetensors)")
    if a.dataset:
        from gpayn_data.integrity import require_intact

        require_intact(a.dataset)
    demo = demo_action_profile(a.dataset) if a.dataset else None
    if demo is not None:
        print(f"demos {a.dataset}: arm still on {100 * demo[1]:.0f} % of frames; mean |action| per dim "
              f"{_fmt(demo[0])}")
    report = {}
    for ckpt in a.checkpoints:
        rows = policy_episodes(ckpt.resolve(), a.episodes, a.seed)
        mean_abs = np.mean([r["mean_abs_action"] for r in rows], axis=0)
        print(f"{ckpt}: mean |action| per dim {_fmt(mean_abs)}")
        for r in rows:
            print(f"  seed {r['seed']}: {r['cause']} after {r['length']} steps; target moved {r['drift_m']} m, "
                  f"{r['drift_rad']} rad")
        report[str(ckpt)] = [{**r, "mean_abs_action": _fmt(r["mean_abs_action"])} for r in rows]
    if a.json:
        a.json.write_text(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
