"""``python -m gpayn_policies.bc_baselines``: ACT and Diffusion Policy trained by stock ``lerobot-train`` on a pair's
demos, evaluated by stock ``lerobot-eval`` on our fixed evaluation states.

Behaviour cloning alone, from the same demos as the RL methods: how far imitation gets. Both commands run as
subprocesses of LeRobot 0.4.4's own CLIs, state-only (``observation.state`` + ``observation.environment_state``);
the env is our LeRobot plugin (``envs.lerobot_env``). ``lerobot-eval`` seeds episode k with ``--seed`` + k
(``eval_policy``'s ``start_seed``, batch size 1), so ``--seed=EVAL_SEED_BASE`` gives it exactly the states our
evaluation uses (``gpayn_policies.evaluation``; each episode's seed is logged by the env and checked here).

Run folder (the RL runs' layout, so the experiment's reports read it)::

    OUT/metrics.jsonl              one row per evaluated checkpoint; ``step`` counts gradient steps (no env steps)
    OUT/bc_config.json             policy, config, dataset, seed, both command lines, software
    OUT/train.log                  lerobot-train's output
    OUT/lerobot_train/             lerobot-train's --output_dir (checkpoints/<step>/pretrained_model, training_state)
    OUT/checkpoints/<step>/        README.md (the card), pretrained_model -> lerobot_train's, eval/ (lerobot-eval's
                                   eval_info.json and eval.log, the env's episodes.jsonl)
    OUT/checkpoints/last -> <step>

Exit codes: 0 ok, 2 bad input (unknown policy, missing dataset, an existing run without ``--resume``), 1 when
lerobot-train or lerobot-eval fails (the last line of its log is printed).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shlex
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from envs.errors import GpaynError, cli_main

BIN = Path(sys.executable).parent
"""lerobot-train and lerobot-eval: the console scripts of this interpreter's environment."""
DEFAULT_EVAL_EPISODES = 20
DEFAULT_MAX_EPISODE_STEPS = 1000
"""The ``cpu`` budget's episode cap (``configs/experiments/*.yaml``), also the demos' cap there."""


class BCRunError(GpaynError):
    """lerobot-train or lerobot-eval failed (exit 1); the message ends with the last line of its log."""


@dataclass(frozen=True)
class ACTBaseline:
    """ACT (Zhao et al. 2023; LeRobot's ``act``) on states, sized for 2 CPU cores (a run ~15 min with evaluations).

    Deviations from the published defaults (``ACTConfig``), each for the CPU budget or the task:

    - ``dim_model`` 256, ``n_heads`` 4, ``dim_feedforward`` 1024, ``n_encoder_layers`` 2, ``n_vae_encoder_layers``
      2 (published 512 / 8 / 3200 / 4 / 4): a state-only input is 3 tokens (latent, robot state, object state), not
      hundreds of image patches; the published width is for ResNet features and costs ~4x the time per step.
    - ``chunk_size`` 20, ``n_action_steps`` 10 (published 100 / 100 at 50 Hz): at our 40 Hz a 100-step open-loop
      chunk is 2.5 s, longer than the whole closing phase, so the policy could not react to touch; 20 steps (0.5 s)
      predicted, 10 (0.25 s) executed before it looks again.
    - ``optimizer_lr`` 1e-4 (published 1e-5 for 100k+ steps with a pretrained backbone): a few thousand steps from
      scratch learn nothing at 1e-5.
    - ``steps`` 3000 (published 100k; about one pass over a 40-demo, 25k-frame dataset at batch 8): the budget. A step
      costs 0.12 CPU-s (0.086 update + 0.038 loading the batch; one torch thread), so training takes ~5-6 min and
      the 5 evaluations of 20 episodes 35-60 s each (reset 0.13-0.36 s, env step 0.7 ms, ``select_action`` 0.9 ms):
      ~9-11 min in all.
    """

    steps: int = 3000
    batch_size: int = 8
    """Published 8."""
    dim_model: int = 256
    n_heads: int = 4
    dim_feedforward: int = 1024
    n_encoder_layers: int = 2
    n_decoder_layers: int = 1
    n_vae_encoder_layers: int = 2
    latent_dim: int = 32
    chunk_size: int = 20
    n_action_steps: int = 10
    optimizer_lr: float = 1e-4


@dataclass(frozen=True)
class DiffusionBaseline:
    """Diffusion Policy (Chi et al. 2023; LeRobot's ``diffusion``, 1-D conv U-Net) on states, sized for 2 CPU cores.

    Deviations from the published defaults (``DiffusionConfig``):

    - ``down_dims`` (64, 128, 256), ``diffusion_step_embed_dim`` 64 (published (512, 1024, 2048) / 128): the
      published U-Net has ~250M parameters; the state-only task (47-d input, 15-d action) does not need them and a
      CPU step would take seconds. The paper's own low-dim runs use (256, 512, 1024); this is a further 4x cut.
    - ``noise_scheduler_type`` DDIM with ``num_inference_steps`` 10 (published DDPM, 100 steps at inference): every
      action chunk costs one U-Net pass per denoising step, so 100 steps would dominate the evaluation time; DDIM is
      trained identically (same 100 training timesteps) and samples in 10.
    - ``batch_size`` 16 (published 64), ``scheduler_warmup_steps`` 100 (published 500 of 200k+), ``steps`` 1500
      (published 200k+; ~1 pass over a 25k-frame dataset): the budget. Loading a sample with its 16-step action
      window costs ~7 ms (LeRobotDataset, no workers), as much as the update: a step is 0.24 CPU-s (0.116 update +
      0.123 loading; one torch thread), so training takes ~5-6 min. The evaluations cost more than ACT's:
      ``select_action`` averages 10 ms (a chunk every 8 env steps is 10 U-Net passes), ~1.5 min per 20 episodes of
      300 steps, 4 min if every episode runs to a 1000-step cap: ~13 min in all, up to ~25.
    - ``horizon`` 16, ``n_obs_steps`` 2 and ``n_action_steps`` 8 (0.2 s at 40 Hz) are the published values.
    """

    steps: int = 1500
    batch_size: int = 16
    down_dims: tuple[int, ...] = (64, 128, 256)
    diffusion_step_embed_dim: int = 64
    n_obs_steps: int = 2
    horizon: int = 16
    n_action_steps: int = 8
    noise_scheduler_type: str = "DDIM"
    num_train_timesteps: int = 100
    num_inference_steps: int = 10
    scheduler_warmup_steps: int = 100


BaselineConfig = ACTBaseline | DiffusionBaseline
POLICIES: dict[str, type[ACTBaseline] | type[DiffusionBaseline]] = {"act": ACTBaseline, "diffusion": DiffusionBaseline}
"""``--policy.type`` of lerobot-train -> the baseline's config."""
RUN_FIELDS = ("steps", "batch_size")
"""Config fields that go to lerobot-train itself, not to ``--policy.*``."""


def _cli_value(value: object) -> str:
    if isinstance(value, tuple | list):
        return "[" + ",".join(str(v) for v in value) + "]"
    return str(value)


def train_command(policy: str, config: BaselineConfig, dataset_root: Path, seed: int, save_every: int,
                  output_dir: Path) -> list[str]:
    """The ``lerobot-train`` command line: stock CLI, CPU, no hub, no W&B, no evaluation during training."""
    cmd = [str(BIN / "lerobot-train"), f"--policy.type={policy}", "--policy.device=cpu", "--policy.push_to_hub=false",
           f"--dataset.repo_id=local/{dataset_root.name}", f"--dataset.root={dataset_root}",
           "--dataset.video_backend=pyav", "--wandb.enable=false", "--eval_freq=0", "--num_workers=0",
           f"--seed={seed}", f"--steps={config.steps}", f"--batch_size={config.batch_size}",
           f"--save_freq={save_every}", f"--log_freq={max(1, min(200, save_every))}", f"--output_dir={output_dir}"]
    if policy == "act":
        cmd.append("--policy.pretrained_backbone_weights=null")  # no images: never fetch ResNet weights
    cmd += [f"--policy.{f.name}={_cli_value(getattr(config, f.name))}" for f in dataclasses.fields(config)
            if f.name not in RUN_FIELDS]
    return cmd


def eval_command(pretrained: Path, obj: str, generator: str, episodes: int, max_episode_steps: int,
                 output_dir: Path) -> list[str]:
    """The ``lerobot-eval`` command line: batch size 1 and ``--seed=EVAL_SEED_BASE``, so episode k starts from our
    evaluation state k; no videos (state-only; LeRobot would render 10 episodes); the env logs every episode."""
    from gpayn_policies.evaluation import EVAL_SEED_BASE

    return [str(BIN / "lerobot-eval"), "--env.discover_packages_path=envs.lerobot_env", "--env.type=gpayn_icub",
            f"--env.object={obj}", f"--env.grasp_generator={generator}", f"--env.episode_length={max_episode_steps}",
            "--env.videos=false", f"--env.episode_log={output_dir / 'episodes.jsonl'}",
            f"--policy.path={pretrained}", "--policy.device=cpu", f"--eval.n_episodes={episodes}",
            "--eval.batch_size=1", f"--seed={EVAL_SEED_BASE}", f"--output_dir={output_dir}"]


def _run(cmd: list[str], log: Path, what: str) -> None:
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "TOKENIZERS_PARALLELISM": "false"}
    with log.open("a") as f:
        proc = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT, env=env, check=False)
    if proc.returncode != 0:
        lines = [x for x in log.read_text(errors="replace").splitlines() if x.strip()]
        raise BCRunError(f"{what} failed (exit {proc.returncode}; log {log}): {lines[-1] if lines else 'no output'}")


def _checkpoints(train_dir: Path) -> list[Path]:
    """lerobot-train's saved steps, in order (``checkpoints/<step>/``; the ``last`` link left out)."""
    folder = train_dir / "checkpoints"
    return sorted((p for p in folder.iterdir() if p.name.isdigit()), key=lambda p: int(p.name)) \
        if folder.is_dir() else []


def metrics_row(step: int, eval_dir: Path, episodes: int) -> dict:
    """One metrics row (the RL runs' keys) from lerobot-eval's ``eval_info.json`` and the env's ``episodes.jsonl``.

    Success per episode is LeRobot's (``info["is_success"]`` at any step); lengths, causes and seeds come from the
    env's log, which must agree with it episode for episode and show the seeds ``EVAL_SEED_BASE + k``."""
    from gpayn_policies.evaluation import EVAL_SEED_BASE, causes_text, states_text, wilson_interval

    info = json.loads((eval_dir / "eval_info.json").read_text())
    task = info["per_task"][0]["metrics"]
    successes = [bool(s) for s in task["successes"]]
    logged = [json.loads(x) for x in (eval_dir / "episodes.jsonl").read_text().splitlines() if x.strip()]
    seeds = [e["seed"] for e in logged]
    if seeds != [EVAL_SEED_BASE + k for k in range(episodes)] or len(successes) != episodes:
        raise BCRunError(f"lerobot-eval in {eval_dir} did not run the evaluation states: {len(successes)} episodes, "
                         f"seeds {seeds}, expected {EVAL_SEED_BASE}..{EVAL_SEED_BASE + episodes - 1}")
    if [e["success"] for e in logged] != successes:
        raise BCRunError(f"lerobot-eval's successes {successes} differ from the env's log in {eval_dir}")
    lengths = [e["length"] for e in logged]
    wins = [n for n, s in zip(lengths, successes, strict=True) if s]
    lo, hi = wilson_interval(len(wins), episodes)
    return {"step": step, "updates": step, "success_rate": len(wins) / episodes, "ci_low": lo, "ci_high": hi,
            "mean_length": sum(lengths) / episodes,
            "mean_steps_to_success": sum(wins) / len(wins) if wins else float("nan"),
            "eval_return": sum(task["sum_rewards"]) / episodes,
            "eval_causes": causes_text(logged), "eval_states": states_text(logged),
            "eval_seed_base": EVAL_SEED_BASE, "eval_s": info["overall"]["eval_s"]}


def write_card(folder: Path, policy: str, meta: dict, history: list[dict]) -> Path:
    """The checkpoint's README.md: what was trained on what and how well it does (front matter read by the reports:
    ``software`` as ``gpayn_policies.provenance`` writes it)."""
    from gpayn_policies.provenance import FRONT_MATTER_KEY, one_line

    last = history[-1]
    command = eval_command(folder / "pretrained_model", meta["object"], meta["generator"], meta["eval_episodes"],
                           meta["max_episode_steps"], folder / "eval")
    front = {"library": "gpayn", "method": policy, "object": meta["object"], "grasp_generator": meta["generator"],
             "observations": "state", "budget": "cpu", "gradient_steps": last["step"],
             "success_rate": last["success_rate"], "eval_episodes": len(last["eval_states"]),
             "dataset": meta["dataset_root"], "trainer": "lerobot-train", FRONT_MATTER_KEY: meta["software"]}
    config = ", ".join(f"{k} {_cli_value(v)}" for k, v in meta["config"].items())
    rows = "\n".join(f"| {h['step']} | {h['success_rate']:.2f} | [{h['ci_low']:.2f}, {h['ci_high']:.2f}] | "
                     f"{h['mean_length']:.0f} | {h['eval_causes']} | `{h['eval_states']}` |" for h in history)
    text = ("---\n" + "".join(f"{k}: {json.dumps(v)}\n" for k, v in front.items()) + "---\n\n"
            f"# {policy} (behaviour cloning) — {meta['object']} / {meta['generator']}\n\n"
            f"LeRobot's `{policy}` trained by stock `lerobot-train` on the demos alone (state-only, CPU budget, "
            f"not the published settings), evaluated by stock `lerobot-eval` on the RL methods' evaluation states "
            f"(seeds {last['eval_seed_base']} + k).\n\n| | |\n|---|---|\n"
            f"| policy / config | `{policy}`: {config} |\n| dataset | `{meta['dataset_root']}` |\n"
            f"| seed | {meta['seed']} |\n| episode cap | {meta['max_episode_steps']} steps |\n"
            f"| software | {one_line(meta['software'])} |\n\n"
            "| gradient steps | success | 95% interval (Wilson) | mean length | causes | states |\n"
            f"|---|---|---|---|---|---|\n{rows}\n\n"
            f"The evaluation of this checkpoint:\n\n```bash\n{shlex.join(command)}\n```\n")
    path = folder / "README.md"
    path.write_text(text)
    return path


RUN_FILES = ("bc_config.json", "metrics.jsonl", "checkpoints", "lerobot_train")
"""What makes a folder hold a run (other files, e.g. the experiment's ``experiment_train.yaml``, do not)."""


def _check_out(out: Path, resume: bool) -> None:
    """As ``gpayn_policies.train``: a run is never overwritten, only continued with ``resume``."""
    if resume:
        if not (out / "bc_config.json").is_file():
            raise FileNotFoundError(f"nothing to resume in {out} (no bc_config.json); drop --resume to start a run")
    elif out.exists() and not out.is_dir():
        raise FileExistsError(f"--out {out} is a file; choose a folder")
    elif any((out / name).exists() for name in RUN_FILES):
        raise FileExistsError(f"{out} already holds a run; pass --resume to continue it or choose another --out")


def run_bc(policy: str, obj: str, generator: str, dataset_root: str | Path, seed: int, out: str | Path,
           steps: int | None = None, eval_every: int | None = None, eval_episodes: int = DEFAULT_EVAL_EPISODES,
           *, max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS, config: BaselineConfig | None = None,
           resume: bool = False) -> Path:
    """Train ``policy`` (``act`` or ``diffusion``) on the dataset at ``dataset_root`` with stock lerobot-train, then
    evaluate every saved checkpoint (every ``eval_every`` gradient steps, default ``steps // 5``, and the last) with
    stock lerobot-eval on ``eval_episodes`` of our evaluation states; returns the last checkpoint's folder.

    ``config`` defaults to the policy's CPU-budget config; ``steps`` overrides its ``steps``. ``resume`` continues a
    run in ``out``: lerobot-train from its last checkpoint (when it had not finished), then the evaluations missing
    from ``metrics.jsonl``."""
    from gpayn_data.transitions import check_dataset
    from gpayn_policies.provenance import software_versions

    if policy not in POLICIES:
        raise GpaynError(f"unknown policy {policy!r}; valid choices: {', '.join(POLICIES)}")
    config = config or POLICIES[policy]()
    if not isinstance(config, POLICIES[policy]):
        raise GpaynError(f"policy {policy!r} needs a {POLICIES[policy].__name__}, got {type(config).__name__}")
    if steps is not None:
        config = dataclasses.replace(config, steps=steps)
    eval_every = eval_every or max(1, config.steps // 5)
    for name, value in (("steps", config.steps), ("eval_every", eval_every), ("eval_episodes", eval_episodes),
                        ("max_episode_steps", max_episode_steps)):
        if value < 1:
            raise GpaynError(f"{name} must be >= 1, got {value}")
    dataset_root, out = Path(dataset_root).resolve(), Path(out)
    _check_out(out, resume)
    check_dataset(dataset_root, "state")  # missing or not ours: one line before anything starts
    out.mkdir(parents=True, exist_ok=True)
    train_dir, ckpts = out / "lerobot_train", out / "checkpoints"
    train_cmd = train_command(policy, config, dataset_root, seed, eval_every, train_dir)
    meta = {"policy": policy, "config": dataclasses.asdict(config), "object": obj, "generator": generator,
            "dataset_root": str(dataset_root), "seed": seed, "eval_every": eval_every, "eval_episodes": eval_episodes,
            "max_episode_steps": max_episode_steps, "train_command": train_cmd, "software": software_versions()}
    if resume:
        meta = {**meta, **{k: v for k, v in json.loads((out / "bc_config.json").read_text()).items()
                           if k in ("config", "seed", "eval_every", "train_command")}}
        config = POLICIES[policy](**{k: tuple(v) if isinstance(v, list) else v for k, v in meta["config"].items()})
    (out / "bc_config.json").write_text(json.dumps(meta, indent=1))

    saved = _checkpoints(train_dir)
    t0 = time.perf_counter()
    if not saved:
        _run(train_cmd, out / "train.log", "lerobot-train")
    elif int(saved[-1].name) < config.steps:
        last_cfg = train_dir / "checkpoints" / "last" / "pretrained_model" / "train_config.json"
        _run([str(BIN / "lerobot-train"), f"--config_path={last_cfg}", "--resume=true"], out / "train.log",
             "lerobot-train --resume")
    train_s = time.perf_counter() - t0

    history_path = out / "metrics.jsonl"
    history = [json.loads(x) for x in history_path.read_text().splitlines()] if history_path.is_file() else []
    done = {h["step"] for h in history}
    if not _checkpoints(train_dir):
        raise BCRunError(f"lerobot-train saved no checkpoint in {train_dir} (log {out / 'train.log'})")
    for saved_step in _checkpoints(train_dir):
        step = int(saved_step.name)
        folder = ckpts / saved_step.name
        if step in done:
            continue
        eval_dir = folder / "eval"
        if eval_dir.exists():  # an evaluation cut off before its row was written: start it again
            shutil.rmtree(eval_dir)
        eval_dir.mkdir(parents=True)
        link = folder / "pretrained_model"
        if not link.is_symlink():
            link.symlink_to(Path("..", "..", "lerobot_train", "checkpoints", saved_step.name, "pretrained_model"))
        tic = time.perf_counter()
        _run(eval_command(link, obj, generator, eval_episodes, max_episode_steps, eval_dir),
             eval_dir / "eval.log", f"lerobot-eval of step {step}")
        row = {**metrics_row(step, eval_dir, eval_episodes), "eval_wall_s": time.perf_counter() - tic,
               "train_s": train_s}
        history.append(row)
        with history_path.open("a") as f:
            f.write(json.dumps(row) + "\n")
        write_card(folder, policy, meta, history)
        last = ckpts / "last"
        if last.is_symlink():
            last.unlink()
        last.symlink_to(saved_step.name)
    return folder


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(2)


@cli_main(failures=(BCRunError,), interrupted="interrupted; rerun with --resume to continue")
def main(argv: list[str] | None = None) -> int:
    ap = _Parser(prog="python -m gpayn_policies.bc_baselines", description=__doc__.splitlines()[0])
    ap.add_argument("--policy", required=True, help=f"LeRobot policy: {', '.join(POLICIES)}")
    ap.add_argument("--object", required=True, help="object of the grasping env, e.g. 004_sugar_box")
    ap.add_argument("--generator", required=True, help="grasp generator: superquadric, vgn, true_pose")
    ap.add_argument("--dataset-root", required=True, help="the pair's demo dataset folder")
    ap.add_argument("--seed", type=int, default=0, help="lerobot-train's seed (evaluation states are fixed)")
    ap.add_argument("--out", required=True, help="run folder (metrics.jsonl, checkpoints/, card)")
    ap.add_argument("--steps", type=int, default=None,
                    help="gradient steps (default: the policy's CPU budget, act 3000, diffusion 1500)")
    ap.add_argument("--eval-every", type=int, default=None, help="gradient steps between checkpoints, each "
                    "evaluated (default steps/5)")
    ap.add_argument("--eval-episodes", type=int, default=DEFAULT_EVAL_EPISODES, help="evaluation states (20)")
    ap.add_argument("--max-episode-steps", type=int, default=DEFAULT_MAX_EPISODE_STEPS, help="episode cap (1000)")
    ap.add_argument("--resume", action="store_true", help="continue the run in --out")
    a = ap.parse_args(argv)
    last = run_bc(a.policy, a.object, a.generator, a.dataset_root, a.seed, a.out, a.steps, a.eval_every,
                  a.eval_episodes, max_episode_steps=a.max_episode_steps, resume=a.resume)
    for row in [json.loads(x) for x in (Path(a.out) / "metrics.jsonl").read_text().splitlines()]:
        print(f"step {row['step']}: success {row['success_rate']:.2f} [{row['ci_low']:.2f}, {row['ci_high']:.2f}] "
              f"over {len(row['eval_states'])}, mean length {row['mean_length']:.0f}, {row['eval_causes']}")
    print(f"final checkpoint: {last}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
