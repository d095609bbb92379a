"""``Run``: everything a training run owns between two env steps, and how it is saved and restored.

The method (built once from ``cfg.method``), the agent it updates, the replay buffer (and the separate demo buffer of
OERLD, RLPD and IBRL), the sampling RNG, the step counter and the evaluation history. ``save`` writes
``checkpoints/<step>/`` (weights, configs, card, training state) and points ``checkpoints/last`` at it; ``restore``
loads ``last`` into the run's own agent so that ``--resume`` continues where the run stopped.
"""

from __future__ import annotations

import csv
import json
import logging
from pathlib import Path

import torch

from gpayn_policies import card, methods, plots
from gpayn_policies.agent import SACAgent
from gpayn_policies.buffer import Batch, ReplayBuffer
from gpayn_policies.checkpoint import load_training_state, load_weights, save_pretrained
from gpayn_policies.provenance import software_versions
from gpayn_policies.train_config import TrainConfig

log = logging.getLogger(__name__)

METRICS_JSONL, METRICS_CSV, CURVE_PNG = "metrics.jsonl", "metrics.csv", "learning_curve.png"


class Run:
    """State of one training run in ``cfg.output``."""

    def __init__(self, cfg: TrainConfig, obs_dim: int, action_dim: int, obs_names: list[str]) -> None:
        self.cfg = cfg
        self.out = Path(cfg.output)
        self.device = torch.device(cfg.device)
        self.obs_dim, self.action_dim, self.obs_names = obs_dim, action_dim, obs_names
        torch.manual_seed(cfg.seed)
        self.method: methods.Method = methods.for_config(cfg.method)
        """The run's method: where the demos go, the schedule, and the update the agent runs."""
        self.agent = SACAgent(obs_dim, action_dim, cfg.method, device=self.device, seed=cfg.seed, method=self.method)
        self.buffer = self._new_buffer()
        self.demo_buffer: ReplayBuffer | None = None
        self.sample_rng = torch.Generator(self.device).manual_seed(cfg.seed)
        self.act_rng = torch.Generator(self.device).manual_seed(cfg.seed + 2)
        """Exploration noise of the training episodes (apart from the updates' RNG: they run in another thread)."""
        self.step = 0
        self.history: list[dict] = []
        self.dataset_info: dict = {}
        software_versions()  # pins the record to the code this process loaded (the card writes it at each save)

    def _new_buffer(self, capacity: int | None = None, keep_demos: bool | None = None) -> ReplayBuffer:
        """The agent buffer (by default), or with ``capacity`` the separate demo buffer; both serve ``n_step``."""
        method = self.cfg.method
        capacity = method.buffer_size if capacity is None else capacity
        return ReplayBuffer(capacity, self.obs_dim, self.action_dim, device=self.device,
                            keep_demos=self.method.keep_demos if keep_demos is None else keep_demos,
                            n_step=method.n_step, gamma=method.gamma)

    def _new_demo_buffer(self, capacity: int) -> ReplayBuffer:
        """A separate demo buffer of ``capacity`` rows (never overwritten: it holds exactly the demos)."""
        return self._new_buffer(capacity, keep_demos=False)

    # --- demonstrations -------------------------------------------------------------------------------------------
    def place_demos(self, demos: Batch, info: dict) -> None:
        """Put the dataset's transitions where the method puts them (``Method.place_demos``)."""
        self.dataset_info = info
        self.demo_buffer = self.method.place_demos(demos, self.buffer, self._new_demo_buffer)

    # --- gradient steps --------------------------------------------------------------------------------------------
    def sample(self, offline: bool = False) -> tuple[Batch, Batch | None]:
        """One update's (batch, demo batch or None), drawn with the run's sampling RNG.

        ``offline`` (the ``offline_updates`` before the first env step): from the demos alone; a method with a
        separate demo buffer then draws its online part from it too (the agent buffer only holds demos by then).
        """
        n_demo = self.method.demo_batch_size
        demo = self.demo_buffer.sample(n_demo, self.sample_rng) if n_demo else None
        source = self.demo_buffer if offline and self.demo_buffer is not None else self.buffer
        return source.sample(self.method.online_batch_size, self.sample_rng, demo_rows=self.method.demo_rows), demo

    def update(self, offline: bool = False) -> dict:
        return self.agent.update(*self.sample(offline))

    def pretrain(self) -> dict:
        """One of the method's pretraining steps (IBRL's BC) on ``batch_size`` demo rows."""
        source = self.demo_buffer if self.demo_buffer is not None else self.buffer
        return self.agent.pretrain(source.sample(self.cfg.method.batch_size, self.sample_rng))

    # --- metrics ----------------------------------------------------------------------------------------------------
    def record(self, row: dict, title: str) -> None:
        self.history.append(row)
        with (self.out / METRICS_JSONL).open("a") as f:
            f.write(json.dumps(row) + "\n")
        with (self.out / METRICS_CSV).open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(row))
            writer.writeheader()
            writer.writerows({k: r.get(k) for k in row} for r in self.history)
        plots.learning_curve(self.history, self.out / CURVE_PNG, title=title)

    # --- checkpoints ----------------------------------------------------------------------------------------------
    def save(self, evaluation: dict | None, videos: dict[str, Path] | None = None) -> Path:
        """Write the checkpoint; ``videos`` (MP4s of this evaluation, anywhere) are moved into its ``videos/``."""
        ckpt = self.out / "checkpoints" / f"{self.step:09d}"
        buf_mb = self.buffer.obs.element_size() * self.buffer.obs.numel() * 2 / 2**20
        extra = {"step": self.step, "history": self.history, "sample_rng": self.sample_rng.get_state().tolist(),
                 "act_rng": self.act_rng.get_state().tolist(), "dataset": self.dataset_info}
        if buf_mb <= self.cfg.save_buffer_max_mb:
            extra["buffer"] = self.buffer.state_tensors()
        save_pretrained(self.agent, ckpt, obs_mode=self.cfg.obs, obs_names=self.obs_names,
                        train_config=self.cfg.to_dict(), training_state=True, extra_state=extra)
        if (self.out / CURVE_PNG).is_file():
            (ckpt / CURVE_PNG).write_bytes((self.out / CURVE_PNG).read_bytes())
        linked = {}
        for kind, video in (videos or {}).items():
            (ckpt / "videos").mkdir(exist_ok=True)
            linked[kind] = f"videos/{video.name}"
            video.replace(ckpt / linked[kind])
        card.write_card(ckpt, self.cfg, self.history, evaluation, self.dataset_info, env_steps=self.step,
                        schedule=self.method.describe(), videos=linked)
        last = self.out / "checkpoints" / "last"
        if last.is_symlink() or last.exists():
            last.unlink()
        last.symlink_to(ckpt.name)
        return ckpt

    def restore(self) -> bool:
        """Load ``checkpoints/last`` (weights, optimizers, RNGs, counters, buffer); False if there is none.

        Returns True with ``needs_demos`` set when the buffer was too large to be saved: the caller refills it from
        the dataset.
        """
        last = self.out / "checkpoints" / "last"
        self.needs_demos = False
        if not last.exists():
            return False
        load_weights(self.agent, last.resolve())
        state = load_training_state(self.agent, last.resolve())
        self.step = int(state["step"])
        self.history = list(state["history"])
        self.dataset_info = dict(state.get("dataset") or {})
        self.sample_rng.set_state(torch.tensor(state["sample_rng"], dtype=torch.uint8))
        self.act_rng.set_state(torch.tensor(state["act_rng"], dtype=torch.uint8))
        if state["buffer"]:
            self.buffer.load_state_tensors(state["buffer"])
        else:
            log.warning("checkpoint has no replay buffer (too large to save): refilled from the dataset only")
            self.buffer = self._new_buffer()
            self.needs_demos = True
        log.info("resumed from %s at step %d", last.resolve(), self.step)
        return True
