"""``python -m gpayn_policies.train``: train SAC, G-PAYN, OERLD or AWAC on the simulated iCub grasping task.

Flags override a ``--config FILE`` (YAML/JSON with the same keys, plus a ``sac:`` section for the SAC core), which
overrides the paper defaults. Checkpoints go to ``OUTPUT/checkpoints/<step>/`` with ``OUTPUT/checkpoints/last``.
Exit codes: 0 ok, 2 bad input or refused, 1 internal error (including NaN/inf losses; the last good checkpoint stays).
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from envs.errors import GpaynError

FLAGS = {  # flag -> (config key, type)
    "--method": ("method", str), "--dataset": ("dataset", str), "--dataset-root": ("dataset_root", str),
    "--dataset-revision": ("dataset_revision", str), "--object": ("object", str), "--generator": ("generator", str),
    "--obs": ("obs", str), "--steps": ("steps", int), "--eval-every": ("eval_every", int),
    "--eval-episodes": ("eval_episodes", int), "--seed": ("seed", int), "--device": ("device", str),
    "--output": ("output", str), "--num-envs": ("num_envs", int), "--budget": ("budget", str),
    "--max-episode-steps": ("max_episode_steps", int), "--ik-failure-reward": ("ik_failure_reward", float),
}
SAC_FLAGS = {"--hidden": ("hidden_sizes", lambda s: tuple(int(x) for x in s.split(","))),
             "--batch-size": ("batch_size", int), "--train-freq": ("train_freq", int),
             "--buffer-size": ("buffer_size", int), "--awac-offline-steps": ("awac_offline_steps", int),
             "--lr": ("actor_lr", float)}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(2)


def build_config(argv: list[str] | None):  # noqa: ANN201
    from gpayn_policies.train_config import TrainConfig, load_config_file

    ap = _Parser(prog="python -m gpayn_policies.train", description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=None)
    for flag, (_, typ) in {**FLAGS, **SAC_FLAGS}.items():
        ap.add_argument(flag, type=str if typ is not int and typ is not float else typ, default=None)
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("-v", "--verbose", action="store_true")
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO if a.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    data = load_config_file(a.config) if a.config else {}
    for flag, (key, _) in FLAGS.items():
        value = getattr(a, flag.lstrip("-").replace("-", "_"))
        if value is not None:
            data[key] = value
    sac = dict(data.get("sac", {}))
    for flag, (key, typ) in SAC_FLAGS.items():
        value = getattr(a, flag.lstrip("-").replace("-", "_"))
        if value is not None:
            sac[key] = typ(value)
            if key == "actor_lr":
                sac["critic_lr"] = sac["alpha_lr"] = sac[key]
    data["sac"] = sac
    data["resume"] = a.resume
    return TrainConfig.from_dict(data)


def main(argv: list[str] | None = None) -> int:
    from gpayn_policies.errors import NonFiniteLossError

    try:
        cfg = build_config(argv)
        out = Path(cfg.output)
        if (out / "checkpoints").exists() and not cfg.resume:
            raise GpaynError(f"{out} already holds a training run; pass --resume to continue it or choose --output")
        from gpayn_policies.trainer import train

        ckpt = train(cfg)
    except NonFiniteLossError as exc:
        print(f"error: training stopped: {exc}", file=sys.stderr)
        return 1
    except (GpaynError, FileNotFoundError, FileExistsError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted; rerun with --resume to continue from the last checkpoint", file=sys.stderr)
        return 130
    print(f"final checkpoint: {ckpt}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
