"""``python -m gpayn_policies.evaluate CHECKPOINT_DIR_OR_REPO``: deterministic evaluation of a trained policy.

Prints and writes (``--out DIR``, default ``<checkpoint>/eval``) the success rate with its 95 % interval, mean steps
to success, per-episode outcomes (``outcomes.csv``, ``summary.json``) and a PNG strip of the first episode.
A hub repo is given as ``hub:ns/name[@rev]``; it is pulled into ``outputs/hub/<ns>/<name>@<rev>`` first.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

from envs.errors import GpaynError, cli_main


@cli_main()
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gpayn_policies.evaluate", description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", help="checkpoint folder, run folder (its checkpoints/last) or hub:ns/name@rev")
    ap.add_argument("--episodes", type=int, default=20, help="deterministic evaluation episodes (default 20)")
    ap.add_argument("--seed", type=int, default=None, help="first evaluation seed (default: the disjoint eval seeds)")
    ap.add_argument("--out", type=Path, default=None, help="output folder (default: next to the checkpoint)")
    ap.add_argument("--no-strip", action="store_true",
                    help="skip the PNG strip (no rendering); the episodes then run in --envs parallel processes")
    ap.add_argument("--envs", type=int, default=2, help="parallel evaluation env processes with --no-strip (2)")
    ap.add_argument("--threads", type=int, default=None, help="torch threads of this process (default 1)")
    ap.add_argument("--video", action="store_true",
                    help="also write MP4s of the first success and the first failure (replayed, whole episodes)")
    ap.add_argument("--video-stride", type=int, default=4, help="render every N-th step of the videos (default 4)")
    a = ap.parse_args(argv)
    if a.episodes < 1:
        raise GpaynError(f"--episodes must be >= 1, got {a.episodes}")
    if a.video_stride < 1:
        raise GpaynError(f"--video-stride must be >= 1, got {a.video_stride}")
    from gpayn_policies.checkpoint import check_clip, from_pretrained, resolve
    from gpayn_policies.evaluation import EVAL_SEED_BASE, evaluate_policy
    from gpayn_policies.train_config import TrainConfig
    from gpayn_policies.trainer import clip_encoder, make_envs, policy_observation

    path = resolve(a.checkpoint)
    agent, config = from_pretrained(path)
    check_clip(config, path)
    tc = json.loads((path / "train_config.json").read_text()) if (path / "train_config.json").is_file() else {}
    if tc and config.get("obs_mode"):  # a pre-format-3 ``state`` checkpoint reads today's ``proprio`` inputs
        tc["obs"] = config["obs_mode"]
    cfg = TrainConfig.from_dict({**tc, "resume": False}) if tc else None
    if cfg is None:
        raise GpaynError(f"{path} has no train_config.json: cannot tell which env to evaluate in")
    from gpayn_policies.threads import configure_threads

    configure_threads(a.threads)
    # the strip renders episode 0 in this process; otherwise the episodes run in parallel env processes
    n_envs = 1 if not a.no_strip else max(1, min(a.envs, a.episodes))
    env = make_envs(cfg, n_envs, processes=n_envs > 1, autoreset=False, render=not a.no_strip)
    frames: list | None = None if a.no_strip else []
    ev = evaluate_policy(agent, env, a.episodes, policy_observation(cfg, clip_encoder(cfg)),
                         seed_base=EVAL_SEED_BASE if a.seed is None else a.seed, frames=frames,
                         record=a.video and cfg.is_grasp_env)
    out = a.out or path / "eval"
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(ev.to_dict(), indent=2))
    with (out / "outcomes.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["seed", "success", "cause", "length", "return"])
        w.writeheader()
        w.writerows(ev.outcomes)
    if frames:
        import numpy as np
        from PIL import Image

        pick = np.linspace(0, len(frames) - 1, min(8, len(frames))).round().astype(int)  # the whole episode
        Image.fromarray(np.concatenate([frames[i] for i in pick], axis=1)).save(out / "episode_strip.png")
    print(f"{path}: success {ev.success_rate:.2f} [{ev.ci_low:.2f}, {ev.ci_high:.2f}] over {ev.episodes} episodes, "
          f"mean length {ev.mean_length:.0f}, mean steps to success {ev.mean_steps_to_success:.0f}")
    for o in ev.outcomes:
        print(f"  seed {o['seed']}: {'success' if o['success'] else 'fail'} ({o['cause']}), {o['length']} steps")
    print(f"wrote {out}/summary.json, outcomes.csv" + (", episode_strip.png" if frames else ""))
    if a.video and cfg.is_grasp_env:
        from gpayn_policies.videos import evaluation_videos

        for kind, video in evaluation_videos(ev, cfg.object, cfg.generator, cfg.max_episode_steps, out / "videos",
                                             a.video_stride, rotation=cfg.rotation,
                                             object_mass=cfg.object_mass).items():
            print(f"wrote {video} (first {kind})")
    env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
