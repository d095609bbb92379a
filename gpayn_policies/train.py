"""``python -m gpayn_policies.train``: train SAC, G-PAYN, OERLD, AWAC, RLPD or IBRL on the simulated iCub grasping task.

Flags override a ``--config FILE`` (YAML/JSON with the same keys; ``method`` is a name or a mapping of the method's
config, e.g. ``method: {name: gpayn, n_step: 3}``; the former ``sac:`` section is still read), which overrides the
paper defaults. Checkpoints go to ``OUTPUT/checkpoints/<step>/`` with ``OUTPUT/checkpoints/last``.
Exit codes: 0 ok, 2 bad input or refused, 1 internal error (including NaN/inf losses; the last good checkpoint stays).
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from envs.errors import GpaynError, cli_main
from gpayn_policies.errors import NonFiniteLossError

FLAGS = {  # flag -> (config key, type, help)
    "--method": ("method", str, "registered method: {methods}"),
    "--dataset": ("dataset", str, "demo dataset repo id, e.g. local/icub_sugar (methods that use demos)"),
    "--dataset-root": ("dataset_root", str, "dataset folder (default datasets/<repo>)"),
    "--dataset-revision": ("dataset_revision", str, "local-hub revision of the dataset (pulled once)"),
    "--env": ("env", str, "Gymnasium env id (default gpayn/ICubGrasp-v0; any Box env, e.g. Pendulum-v1)"),
    "--object": ("object", str, "object of the grasping env: a proxy (default 004_sugar_box), a real mesh "
                 "(004_sugar_box_mesh, ...) or a mesh file (OBJ/GLB/GLTF/STL/PLY, metres; needs --object-mass)"),
    "--object-mass": ("object_mass", float, "mass [kg] of a mesh-file --object"),
    "--generator": ("generator", str, "grasp generator: superquadric, vgn, true_pose"),
    "--obs": ("obs", str, "observations: state (42-d Markov), proprio (the paper's 23 non-visual inputs) or vision "
              "(23-d + 2560-d CLIP/Flare, the paper's)"),
    "--steps": ("steps", int, "online env steps (paper 5e6)"),
    "--eval-every": ("eval_every", int, "env steps between evaluations and checkpoints"),
    "--eval-episodes": ("eval_episodes", int, "deterministic episodes per evaluation"),
    "--eval-videos": ("eval_videos", str, "MP4s of the first success and failure of an evaluation, linked from "
                      "the card: none (default), final or all"),
    "--eval-envs": ("eval_envs", int, "parallel evaluation env processes (default 2)"),
    "--seed": ("seed", int, "seed of the networks, sampling and training episodes"),
    "--device": ("device", str, "cpu or cuda (learner and, in vision mode, CLIP)"),
    "--learner": ("learner", str, "where update rounds run: process (default on CPU) or thread (default on CUDA)"),
    "--learner-lag": ("learner_lag", int, "update rounds in flight; the acting policy is at most this many rounds old "
                      "(default 1: strict alternation; more helps where the learner is the bottleneck)"),
    "--threads": ("threads", int, "torch threads of the learner (default 1; printed at start)"),
    "--output": ("output", str, "run folder (metrics, learning curve, checkpoints)"),
    "--num-envs": ("num_envs", int, "training envs (default 1)"),
    "--budget": ("budget", str, "label on plots and cards: paper, cpu or custom"),
    "--max-episode-steps": ("max_episode_steps", int, "episode cap (paper 2000)"),
    "--reward": ("reward", str, "reward variant: paper (-1 on every non-success end, IK failure included; default) "
                 "or reference (the reference code: IK failure ends without a penalty)"),
}
SAC_FLAGS = {
    "--hidden": ("hidden_sizes", lambda s: tuple(int(x) for x in s.split(",")), "hidden layer widths, e.g. 256,256"),
    "--batch-size": ("batch_size", int, "transitions per gradient step (256)"),
    "--train-freq": ("train_freq", int, "env steps between update rounds (10; AWAC 1)"),
    "--buffer-size": ("buffer_size", int, "replay buffer capacity (1e6)"),
    "--offline-steps": ("offline_steps", int, "AWAC: offline gradient steps on the demos (25000)"),
    "--lr": ("actor_lr", float, "Adam learning rate of actor, critic and temperature (3e-4)"),
    "--precision": ("matmul_precision", str, "fp32 (paper), bf16 (wide layers; fast on AMX CPUs) or auto"),
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(2)


def build_config(argv: list[str] | None):  # noqa: ANN201
    from gpayn_policies.train_config import TrainConfig, load_config_file, migrate_legacy_method

    ap = _Parser(prog="python -m gpayn_policies.train", description=__doc__.splitlines()[0])
    from gpayn_policies.methods import available

    ap.add_argument("--config", default=None, help="YAML/JSON file with the same keys (method: NAME or "
                    "method: {name: NAME, field: value, ...})")
    for flag, (_, typ, text) in {**FLAGS, **SAC_FLAGS}.items():
        ap.add_argument(flag, type=str if typ is not int and typ is not float else typ, default=None,
                        help=text.format(methods=", ".join(available())))
    ap.add_argument("--resume", action="store_true", help="continue the run in --output from its last checkpoint")
    ap.add_argument("--no-rotation", action="store_true",
                    help="12-D action without wrist rotation (fixed at 0, as in every demo); not the paper's")
    ap.add_argument("--no-fast-resets", action="store_true",
                    help="compute every reset when asked (default: the next training reset is prefetched in a helper "
                    "process and evaluation resets are remembered; the episodes are identical)")
    ap.add_argument("-v", "--verbose", action="store_true", help="log at INFO level")
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO if a.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    data = migrate_legacy_method(load_config_file(a.config)) if a.config else {}
    method = data.get("method", TrainConfig.method)
    method = {"name": method} if isinstance(method, str) else dict(method)
    for flag, (key, _, _) in FLAGS.items():
        value = getattr(a, flag.lstrip("-").replace("-", "_"))
        if value is not None:
            if key == "method":
                method["name"] = value
            else:
                data[key] = value
    for flag, (key, typ, _) in SAC_FLAGS.items():
        value = getattr(a, flag.lstrip("-").replace("-", "_"))
        if value is not None:
            method[key] = typ(value)
            if key == "actor_lr":
                method["critic_lr"] = method["alpha_lr"] = method[key]
    data["method"] = method
    data["resume"] = a.resume
    if a.no_rotation:
        data["rotation"] = False
    if a.no_fast_resets:
        data["fast_resets"] = False
    return TrainConfig.from_dict(data)


@cli_main(failures=(NonFiniteLossError,),
          interrupted="interrupted; rerun with --resume to continue from the last checkpoint")
def main(argv: list[str] | None = None) -> int:
    try:
        cfg = build_config(argv)
    except TypeError as exc:  # a config value of the wrong type
        raise GpaynError(str(exc)) from None
    out = Path(cfg.output)
    if (out / "checkpoints").exists() and not cfg.resume:
        raise GpaynError(f"{out} already holds a training run; pass --resume to continue it or choose --output")
    from gpayn_policies.trainer import dataset_root, train

    if cfg.uses_demos and not cfg.resume and not cfg.dataset_revision:
        from gpayn_policies.dataset_buffer import check_dataset

        check_dataset(dataset_root(cfg), cfg.obs)  # a missing or damaged dataset: one line before any env starts
    print(f"final checkpoint: {train(cfg)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
