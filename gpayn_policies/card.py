"""The evaluation card (``README.md``) of a checkpoint: what was trained on what, and how well it does."""

from __future__ import annotations

import json
from pathlib import Path

from gpayn_policies.networks import resolve_precision
from gpayn_policies.provenance import FRONT_MATTER_KEY, one_line, software_versions
from gpayn_policies.train_config import TrainConfig

OBS_TEXT = {"state": "42-d Markov state: hand, touch, IK target offset, object pose relative to the hand (the camera's "
                     "stand-in) and height",
            "proprio": "the paper's 23 non-visual inputs: proprioception + touch + object centre",
            "vision": "23-d proprio + 2560-d CLIP/Flare"}


def _fmt(x: object, digits: int = 2) -> str:
    return f"{x:.{digits}f}" if isinstance(x, float) and x == x else str(x)


def write_card(folder: Path, cfg: TrainConfig, history: list[dict], evaluation: dict | None, dataset: dict,
               env_steps: int, schedule: str = "", videos: dict[str, str] | None = None) -> Path:
    ev = evaluation or {}
    software = software_versions()
    video_lines = "".join(f"- [{kind} (MP4)]({name})\n" for kind, name in (videos or {}).items())
    video_block = (f"\nVideos of this evaluation (whole episodes, replayed):\n\n{video_lines}" if video_lines else "")
    budget = {"cpu": "**CPU budget (reduced settings, not the paper's)**", "paper": "paper settings",
              "custom": "custom settings"}[cfg.budget]
    dataset_line = (f"`{dataset.get('repo_id')}` @ `{dataset.get('revision') or 'local copy'}` "
                    f"({dataset.get('transitions')} transitions, demo success {_fmt(dataset.get('successful_demo_rate'))})"
                    if dataset else "none (plain SAC)")
    front = {"library": "gpayn", "method": cfg.method.name, "update_schedule": schedule, "object": cfg.object, "grasp_generator": cfg.generator,
             "observations": cfg.obs, "reward": cfg.reward, "budget": cfg.budget, "env_steps": env_steps,
             "success_rate": ev.get("success_rate"), "eval_episodes": ev.get("episodes"),
             "dataset": dataset.get("repo_id"), "dataset_revision": dataset.get("revision"),
             FRONT_MATTER_KEY: software}
    rows = "\n".join(f"| {h['step']} | {_fmt(h['success_rate'])} | [{_fmt(h['ci_low'])}, {_fmt(h['ci_high'])}] | "
                     f"{_fmt(h['mean_length'], 0)} | {_fmt(h['eval_return'], 1)} |" for h in history)
    text = f"""---
{chr(10).join(f"{k}: {json.dumps(v)}" for k, v in front.items())}
---

# {cfg.method.name} — {cfg.object} / {cfg.generator}

A G-PAYN-family grasping policy for the simulated iCub right hand (gpayn), trained with {budget}.

| | |
|---|---|
| method | `{cfg.method.name}` |
| object / grasp generator | `{cfg.object}` / `{cfg.generator}` |
| observations | `{cfg.obs}` ({OBS_TEXT.get(cfg.obs, cfg.obs)}) |
| demo dataset | {dataset_line} |
| environment steps | {env_steps} |
| network | 2 x {cfg.method.hidden_sizes[0]} ReLU (actor and each critic), batch {cfg.method.batch_size} |
| update schedule | {schedule} |
| entropy temperature | initial {cfg.method.initial_alpha:g}, target entropy {cfg.method.target_entropy}, {"learned" if cfg.method.learn_alpha else "fixed"} |
| evaluated actor | {f"averaged (Polyak, tau {cfg.method.actor_ema_tau:g} per update)" if cfg.method.actor_ema_tau > 0 else "online (the paper's)"} |
| matmul precision | {resolve_precision(cfg.method.matmul_precision, cfg.device)} (configured `{cfg.method.matmul_precision}`) |
| reward | `{cfg.reward}` ({"-1 on every non-success end, IK failure included" if cfg.reward == "paper" else "reference code: IK failure ends without a penalty"}) |
| seed / device | {cfg.seed} / {cfg.device} |
| software | {one_line(software)} |

## Evaluation

Deterministic policy (tanh of the mean), {ev.get("episodes", "?")} episodes with seeds disjoint from training:

| success rate | 95% interval (Wilson) | mean episode length | mean steps to success | mean return |
|---|---|---|---|---|
| {_fmt(ev.get("success_rate"))} | [{_fmt(ev.get("ci_low"))}, {_fmt(ev.get("ci_high"))}] | {_fmt(ev.get("mean_length"), 0)} | {_fmt(ev.get("mean_steps_to_success"), 0)} | {_fmt(ev.get("mean_return"), 1)} |

{video_block}
![learning curve](learning_curve.png)

| env steps | success | 95% interval | mean length | return |
|---|---|---|---|---|
{rows}

## Use

```python
from gpayn_policies.checkpoint import from_pretrained
agent, config = from_pretrained("{folder}")
```

```bash
python -m gpayn_policies.evaluate {folder} --episodes 20
```
"""
    path = Path(folder) / "README.md"
    path.write_text(text)
    return path
