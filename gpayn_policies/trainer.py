"""Online training on the grasping env, read top to bottom (CleanRL style):

1. build the env(s), the agent and the replay buffer; put the dataset's demonstrations where the method wants them
   (G-PAYN: the agent buffer, oldest-first replacement; OERLD: a separate frozen buffer; AWAC: the agent buffer
   after ``awac_offline_steps`` offline updates);
2. act with the stochastic policy in ``num_envs`` envs, store transitions (terminated and truncated apart; the
   true final observation of an auto-reset episode is kept), update on the method's schedule;
3. every ``eval_every`` steps: deterministic evaluation, a metrics line (JSONL + CSV), the learning curve PNG, and a
   checkpoint ``checkpoints/<step>/`` (``checkpoints/last`` points at the newest);
4. on NaN/inf losses stop with a clear message; the last good checkpoint stays.
"""

from __future__ import annotations

import csv
import json
import logging
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from tqdm import tqdm

from gpayn_policies import card, plots
from gpayn_policies.agent import SACAgent
from gpayn_policies.buffer import ReplayBuffer
from gpayn_policies.checkpoint import load_training_state, save_pretrained
from gpayn_policies.dataset_buffer import load_transitions
from gpayn_policies.evaluation import evaluate_policy
from gpayn_policies.observation import flatten, obs_dim
from gpayn_policies.train_config import TrainConfig

log = logging.getLogger(__name__)

METRICS_JSONL, METRICS_CSV, CURVE_PNG = "metrics.jsonl", "metrics.csv", "learning_curve.png"


def make_env(cfg: TrainConfig, render: bool = False) -> gym.Env:
    from envs import ICubGraspEnv

    return ICubGraspEnv(object=cfg.object, grasp_generator=cfg.generator, obs_mode=cfg.obs,
                        max_episode_steps=cfg.max_episode_steps, render_mode="rgb_array" if render else None,
                        ik_failure_reward=cfg.ik_failure_reward)


def _vector_env(cfg: TrainConfig) -> gym.vector.VectorEnv:
    fns = [lambda: make_env(cfg) for _ in range(cfg.num_envs)]
    mode = gym.vector.AutoresetMode.SAME_STEP
    if cfg.num_envs == 1:
        return gym.vector.SyncVectorEnv(fns, autoreset_mode=mode)
    return gym.vector.AsyncVectorEnv(fns, autoreset_mode=mode, context="spawn")


def _flat_batch(obs: dict[str, np.ndarray], mode: str) -> np.ndarray:
    n = next(iter(obs.values())).shape[0]
    return np.stack([flatten({k: v[i] for k, v in obs.items()}, mode) for i in range(n)])  # type: ignore[arg-type]


def dataset_root(cfg: TrainConfig) -> Path:
    """The demo dataset folder: a hub revision is pulled once into ``datasets/.hub/<repo>@<rev>``."""
    from gpayn_data.metadata import default_root

    if cfg.dataset_revision:
        from gpayn_data import hub

        dest = Path("datasets/.hub") / f"{cfg.dataset}@{cfg.dataset_revision}"
        if not (dest / "meta/info.json").is_file():
            hub.pull(cfg.dataset, revision=cfg.dataset_revision, dest=dest, repo_type="dataset")
        return dest
    return Path(cfg.dataset_root) if cfg.dataset_root else default_root(cfg.dataset or "")


class Trainer:
    def __init__(self, cfg: TrainConfig) -> None:
        self.cfg = cfg
        self.out = Path(cfg.output)
        self.device = torch.device(cfg.device)
        self.obs_dim = obs_dim(cfg.obs)
        torch.manual_seed(cfg.seed)
        self.agent = SACAgent(self.obs_dim, 15, cfg.sac, device=self.device, seed=cfg.seed)
        keep = cfg.method == "gpayn" and cfg.sac.demo_replacement == "keep_demos"
        self.buffer = ReplayBuffer(cfg.sac.buffer_size, self.obs_dim, 15, device=self.device, keep_demos=keep)
        self.demo_buffer: ReplayBuffer | None = None
        self.sample_rng = torch.Generator(self.device).manual_seed(cfg.seed)
        self.step = 0
        self.history: list[dict] = []
        self.dataset_info: dict = {}

    # --- demonstrations ---------------------------------------------------------------------------------------
    def load_demos(self) -> None:
        if self.cfg.method == "sac":
            return
        root = dataset_root(self.cfg)
        demos = load_transitions(root, mode=self.cfg.obs, device=self.device)
        self.dataset_info = {"repo_id": self.cfg.dataset, "root": str(root), "revision": self.cfg.dataset_revision,
                             "transitions": len(demos), "successful_demo_rate": _demo_success(root)}
        if self.cfg.method == "oerld":
            self.demo_buffer = ReplayBuffer(len(demos), self.obs_dim, 15, device=self.device)
            self.demo_buffer.extend(demos)
        else:
            self.buffer.extend(demos)
        log.info("loaded %d demo transitions from %s", len(demos), root)

    # --- updates ------------------------------------------------------------------------------------------------
    def update(self) -> dict:
        cfg = self.cfg.sac
        demo = self.demo_buffer.sample(cfg.oerld_demo_batch, self.sample_rng) if self.demo_buffer else None
        return self.agent.update(self.buffer.sample(cfg.batch_size, self.sample_rng), demo)

    # --- checkpoints ----------------------------------------------------------------------------------------------
    def save(self, evaluation: dict | None, final: bool = False) -> Path:
        ckpt = self.out / "checkpoints" / f"{self.step:09d}"
        buf_mb = self.buffer.obs.element_size() * self.buffer.obs.numel() * 2 / 2**20
        extra = {"step": self.step, "history": self.history, "sample_rng": self.sample_rng.get_state().tolist(),
                 "dataset": self.dataset_info}
        if buf_mb <= self.cfg.save_buffer_max_mb:
            extra["buffer"] = self.buffer.state_tensors()
        save_pretrained(self.agent, ckpt, obs_mode=self.cfg.obs, obs_names=_obs_names(self.cfg.obs),
                        train_config=self.cfg.to_dict(), training_state=True, extra_state=extra)
        if (self.out / CURVE_PNG).is_file():
            (ckpt / CURVE_PNG).write_bytes((self.out / CURVE_PNG).read_bytes())
        card.write_card(ckpt, self.cfg, self.history, evaluation, self.dataset_info, env_steps=self.step)
        last = self.out / "checkpoints" / "last"
        if last.is_symlink() or last.exists():
            last.unlink()
        last.symlink_to(ckpt.name)
        return ckpt

    def restore(self) -> bool:
        last = self.out / "checkpoints" / "last"
        if not last.exists():
            return False
        from gpayn_policies.checkpoint import from_pretrained

        loaded, _ = from_pretrained(last.resolve(), device=self.device)
        for name in ("actor", "critic", "critic_target"):
            getattr(self.agent, name).load_state_dict(getattr(loaded, name).state_dict())
        with torch.no_grad():
            self.agent.log_alpha.copy_(loaded.log_alpha)
        state = load_training_state(self.agent, last.resolve())
        self.step = int(state["step"])
        self.history = list(state["history"])
        self.sample_rng.set_state(torch.tensor(state["sample_rng"], dtype=torch.uint8))
        if state["buffer"]:
            self.buffer.load_state_tensors(state["buffer"])
        else:
            log.warning("checkpoint has no replay buffer (too large to save): refilled from the dataset only")
            self.buffer = ReplayBuffer(self.cfg.sac.buffer_size, self.obs_dim, 15, device=self.device)
            self.load_demos()
        log.info("resumed from %s at step %d", last.resolve(), self.step)
        return True

    # --- logging ----------------------------------------------------------------------------------------------------
    def record(self, row: dict) -> None:
        self.history.append(row)
        with (self.out / METRICS_JSONL).open("a") as f:
            f.write(json.dumps(row) + "\n")
        with (self.out / METRICS_CSV).open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(self.history[-1]))
            writer.writeheader()
            writer.writerows({k: r.get(k) for k in self.history[-1]} for r in self.history)
        plots.learning_curve(self.history, self.out / CURVE_PNG, title=_title(self.cfg))


def _causes(outcomes: list[dict]) -> str:
    """How the evaluation episodes ended, e.g. "ik_failure:7 success:3"."""
    from collections import Counter

    return " ".join(f"{k}:{v}" for k, v in sorted(Counter(str(o["cause"]) for o in outcomes).items()))


def _title(cfg: TrainConfig) -> str:
    budget = {"cpu": "CPU budget (reduced)", "paper": "paper budget", "custom": "custom budget"}[cfg.budget]
    return f"{cfg.method} on {cfg.object} / {cfg.generator}, {cfg.obs} obs, {budget}"


def _obs_names(mode: str) -> list[str]:
    from gpayn_data.features import STATE_NAMES

    return list(STATE_NAMES) + ([f"flare.{i}" for i in range(2560)] if mode == "vision" else [])


def _demo_success(root: Path) -> float | None:
    try:
        from gpayn_data.metadata import episodes

        return float(episodes(root=root)["success"].mean())
    except Exception:  # noqa: BLE001 - informational only
        return None


def train(cfg: TrainConfig) -> Path:
    """Run (or resume) a training run; returns the final checkpoint folder."""
    from gpayn_policies.errors import NonFiniteLossError

    # Denormal floats (AWAC's weight decay drives unused weights towards 0) make CPU matmuls ~20x slower.
    torch.set_flush_denormal(True)
    t = Trainer(cfg)
    t.out.mkdir(parents=True, exist_ok=True)
    (t.out / "train_config.json").write_text(json.dumps(cfg.to_dict(), indent=2))
    resumed = cfg.resume and t.restore()
    if not resumed:
        for stale in (METRICS_JSONL, METRICS_CSV):
            (t.out / stale).unlink(missing_ok=True)
        t.load_demos()
        if cfg.method == "awac":
            for _ in tqdm(range(cfg.sac.awac_offline_steps), desc="awac offline", unit="upd", dynamic_ncols=True):
                t.update()
    last = t.out / "checkpoints" / "last"
    if resumed and t.step >= cfg.steps:
        log.warning("%s already reached %d steps; nothing to train", t.out, t.step)
        return last.resolve()
    envs = _vector_env(cfg)
    eval_env = make_env(cfg)
    every, n_updates = cfg.sac.update_schedule
    obs, _ = envs.reset(seed=[cfg.seed * 1000 + t.step + i for i in range(cfg.num_envs)])
    obs_flat = _flat_batch(obs, cfg.obs)
    bar = tqdm(total=cfg.steps, initial=t.step, unit="step", desc=cfg.method, dynamic_ncols=True)
    episodes, successes, t0, steps0 = 0, 0, time.perf_counter(), t.step
    next_eval = (t.step // cfg.eval_every + 1) * cfg.eval_every
    metrics: dict = {}
    try:
        while t.step < cfg.steps:
            with torch.no_grad():
                actions = t.agent.act(torch.from_numpy(obs_flat)).cpu().numpy()
            next_obs, rewards, terms, truncs, infos = envs.step(actions)
            next_flat = _flat_batch(next_obs, cfg.obs)
            real_next = next_flat.copy()
            done = terms | truncs
            if done.any():
                final = infos["final_obs"]
                for i in np.nonzero(done)[0]:
                    real_next[i] = flatten(final[i], cfg.obs)
                    episodes += 1
                    successes += bool(infos["final_info"]["is_success"][i])
            t.buffer.add_batch(torch.from_numpy(obs_flat), torch.from_numpy(actions.astype(np.float32)),
                               torch.from_numpy(rewards.astype(np.float32)), torch.from_numpy(real_next),
                               torch.from_numpy(terms), torch.from_numpy(truncs))
            obs_flat = next_flat
            before = t.step
            t.step += cfg.num_envs
            rounds = t.step // every - before // every
            if len(t.buffer) >= cfg.sac.batch_size:
                for _ in range(rounds * n_updates):
                    metrics = t.update()
            bar.update(cfg.num_envs)
            sps = (t.step - steps0) / max(time.perf_counter() - t0, 1e-9)
            bar.set_postfix(sps=f"{sps:.0f}", eps=episodes, success=f"{successes}/{episodes}", refresh=False)
            if t.step >= next_eval or t.step >= cfg.steps:
                ev = evaluate_policy(t.agent, eval_env, cfg.eval_episodes, cfg.obs)
                row = {"step": t.step, "updates": t.agent.num_updates, "success_rate": ev.success_rate,
                       "ci_low": ev.ci_low, "ci_high": ev.ci_high, "mean_length": ev.mean_length,
                       "mean_steps_to_success": ev.mean_steps_to_success, "eval_return": ev.mean_return,
                       "train_episodes": episodes, "train_success": successes / max(episodes, 1),
                       "eval_causes": _causes(ev.outcomes),
                       "steps_per_s": sps, "wall_s": time.perf_counter() - t0, "alpha": t.agent.alpha,
                       **{k: float(v) for k, v in dict(metrics).items()}}
                t.record(row)
                bar.write(f"step {t.step}: eval success {ev.success_rate:.2f} [{ev.ci_low:.2f}, {ev.ci_high:.2f}] "
                          f"over {ev.episodes}, mean length {ev.mean_length:.0f}, {sps:.0f} steps/s")
                ckpt = t.save(ev.to_dict())
                next_eval += cfg.eval_every
    except NonFiniteLossError as exc:
        bar.close()
        raise NonFiniteLossError(exc.losses, exc.update) from None
    finally:
        bar.close()
        envs.close()
        eval_env.close()
    return ckpt
