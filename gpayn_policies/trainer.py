"""The training loop of every method, read top to bottom (CleanRL style):

1. threads, envs (``num_envs`` worker processes + ``eval_envs`` evaluation processes), the run (agent, buffers);
   the dataset's demonstrations go where the method puts them; the method's pretraining steps (IBRL's BC actor)
   and ``method.offline_updates`` gradient steps run on the demos alone (AWAC: 25k);
2. each step: act with the stochastic policy on all envs, send the actions to the env processes, hand the update
   round that is due to the learner (``learner.py``: it runs while the envs simulate, and the envs are driven by a
   copy of the actor refreshed from the round ``learner_lag`` rounds back when the next round is queued), then
   store the transitions (terminated and truncated apart; the true final observation of an auto-reset episode; a
   diverged-simulation step is never stored);
3. every ``eval_every`` steps: deterministic evaluation in parallel envs, a metrics line (JSONL + CSV), the
   learning-curve PNG and a checkpoint ``checkpoints/<step>/`` (``checkpoints/last`` points at the newest); the
   training episodes then restart from seeds derived from the step, exactly as a ``--resume`` from that checkpoint
   does, so an interrupted and resumed run equals an uninterrupted one bit for bit (the cut episode's transitions
   stay in the buffer, each bootstrapping from its real next state);
4. NaN/inf losses stop with a clear message; the last good checkpoint stays.

Overlap: the round due at step t samples transitions up to t-1 (the one being simulated is stored after it) and the
acting policy lags the learner by at most ``learner_lag`` rounds (``learner_lag * train_freq`` steps); on 2 cores
the learner and the envs run side by side. Both are deterministic, so runs (and resumed runs) repeat exactly.
The same loop trains on any Box env (``cfg.env``, e.g. Pendulum-v1), which is how the SAC core is checked.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from tqdm import tqdm

from envs.make import vector_env
from envs.reward import UNLEARNABLE_CAUSES
from gpayn_policies.buffer import Batch
from gpayn_policies.dataset_buffer import load_transitions
from gpayn_policies.errors import NonFiniteLossError, PolicyConfigError
from gpayn_policies.evaluation import causes_text, evaluate_policy, states_text
from gpayn_policies.learner import make_learner
from gpayn_policies.numpy_actor import NumpyActor
from gpayn_policies.policy_obs import PolicyObservation
from gpayn_policies.run import METRICS_CSV, METRICS_JSONL, Run
from gpayn_policies.threads import configure_threads
from gpayn_policies.train_config import TrainConfig
from gpayn_policies.videos import evaluation_videos

log = logging.getLogger(__name__)

StepHook = Callable[[np.ndarray], None]


# --- building blocks ------------------------------------------------------------------------------------------------
def env_kwargs(cfg: TrainConfig, render: bool = False) -> dict:
    """Constructor options of one env process (vision envs send their images; CLIP runs batched here)."""
    if not cfg.is_grasp_env:
        return {}
    return {"object": cfg.object, "object_mass": cfg.object_mass, "grasp_generator": cfg.generator, "obs_mode": cfg.obs,
            "max_episode_steps": cfg.max_episode_steps, "reward": cfg.reward, "rotation": cfg.rotation,
            "encode_clip": False, "render_mode": "rgb_array" if render else None}


def make_envs(cfg: TrainConfig, n: int, *, processes: bool, autoreset: bool, render: bool = False
              ) -> gym.vector.VectorEnv:
    """Training envs (``autoreset``) prefetch their resets when they step in this process (a vector env's worker
    processes are daemons and cannot start the helper); evaluation envs remember their seeds' resets."""
    kwargs = env_kwargs(cfg, render)
    if kwargs and cfg.fast_resets:
        if autoreset:
            kwargs["prefetch_resets"] = not processes
        else:
            kwargs["memo_resets"] = True
    return vector_env(cfg.env, n, processes=processes, autoreset=autoreset, **kwargs)


def policy_observation(cfg: TrainConfig, clip: object | None) -> PolicyObservation:
    from envs.observation import observation_spec

    return PolicyObservation(observation_spec(cfg.obs) if cfg.is_grasp_env else None, clip)


def clip_encoder(cfg: TrainConfig) -> object | None:
    """CLIP on the training device, shared by the training and evaluation envs (vision mode only)."""
    if not (cfg.is_grasp_env and cfg.obs == "vision"):
        return None
    from envs.perception.clip_flare import ClipEncoder

    return ClipEncoder(device=cfg.device)


def obs_layout(cfg: TrainConfig, envs: gym.vector.VectorEnv) -> tuple[int, int, list[str]]:
    """(obs_dim, action_dim, observation names) of the policy."""
    action_dim = int(np.prod(envs.single_action_space.shape))
    if cfg.is_grasp_env:
        from envs.observation import observation_spec

        spec = observation_spec(cfg.obs)
        return spec.dim, action_dim, list(spec.names)
    dim = int(np.prod(envs.single_observation_space.shape))
    return dim, action_dim, [f"obs.{i}" for i in range(dim)]


def dataset_root(cfg: TrainConfig) -> Path:
    """The demo dataset folder: a hub revision is pulled once into ``datasets/.hub/<repo>@<rev>``."""
    from gpayn_data.metadata import default_root
    from gpayn_data.transitions import is_dataset

    if cfg.dataset_revision:
        from gpayn_data import hub

        dest = Path("datasets/.hub") / f"{cfg.dataset}@{cfg.dataset_revision}"
        if not is_dataset(dest):
            hub.pull(cfg.dataset, revision=cfg.dataset_revision, dest=dest, repo_type="dataset")
        return dest
    return Path(cfg.dataset_root) if cfg.dataset_root else default_root(cfg.dataset or "")


def load_demos(run: Run) -> None:
    cfg = run.cfg
    root = dataset_root(cfg)
    demos = load_transitions(root, mode=cfg.obs, device=run.device)
    if cfg.is_grasp_env and not cfg.rotation:
        demos = without_rotation(demos)
    info = {"repo_id": cfg.dataset, "root": str(root), "revision": cfg.dataset_revision,
            "transitions": len(demos), "successful_demo_rate": _demo_success(root)}
    run.place_demos(demos, info)
    log.info("loaded %d demo transitions from %s (%s)", len(demos), root, run.method.demos)


def without_rotation(demos: Batch) -> Batch:
    """The demos with the 12-D action of a ``rotation=False`` env (their rotation deltas are all 0, checked)."""
    from envs.icub_grasp_env import ROTATION_DIMS, active_action_dims

    if bool(demos.action[:, list(ROTATION_DIMS)].abs().max() > 0):
        raise PolicyConfigError("these demonstrations rotate the wrist; they cannot train a policy without rotation")
    return dataclasses.replace(demos, action=demos.action[:, torch.as_tensor(active_action_dims(False))])


def _demo_success(root: Path) -> float | None:
    try:
        from gpayn_data.metadata import episodes

        return float(episodes(root=root)["success"].mean())
    except Exception:  # noqa: BLE001 - informational only
        return None


def pretrain(run: Run) -> None:
    """The method's pretraining steps on the demos (IBRL: BC of its proposal actor), with the loss logged."""
    steps = run.method.pretrain_steps
    first = last = None
    for _ in tqdm(range(steps), desc=f"{run.cfg.method.name} pretraining", unit="upd", dynamic_ncols=True,
                  disable=not steps):
        last = run.pretrain()
        first = first or dict(last)
    if last is not None:
        log.warning("%s: %d pretraining steps on the demos: %s", run.cfg.method.name, steps,
                    ", ".join(f"{k} {first[k]:.4g} -> {v:.4g}" for k, v in last.items()))


def _title(cfg: TrainConfig) -> str:
    budget = {"cpu": "CPU budget (reduced)", "paper": "paper budget", "custom": "custom budget"}[cfg.budget]
    where = f"{cfg.object} / {cfg.generator}" if cfg.is_grasp_env else cfg.env
    return f"{cfg.method.name} on {where}, {cfg.obs} obs, {budget}"


def _final_flags(infos: dict, key: str, n: int, default: object) -> np.ndarray:
    final = infos.get("final_info", {})
    return np.asarray(final.get(key, np.full(n, default)))


def _reset_counts(envs: gym.vector.VectorEnv) -> dict[str, int]:
    """Training resets prefetched by the helper process vs computed in the loop (``envs.fast_resets``)."""
    counts: Counter = Counter()
    for env in getattr(envs, "envs", ()):
        counts.update(getattr(env, "stats", {}))
    return {f"resets_{k}": v for k, v in sorted(counts.items())}


def _episode_seeds(cfg: TrainConfig, step: int) -> list[int]:
    return [cfg.seed * 1_000_003 + step + i for i in range(cfg.num_envs)]


# --- the loop -----------------------------------------------------------------------------------------------------
def train(cfg: TrainConfig, on_step: StepHook | None = None) -> Path:
    """Run (or resume) a training run; returns the final checkpoint folder. ``on_step(actions)`` sees every action
    batch sent to the envs (the throughput benchmark replays them without learning)."""
    threads = configure_threads(cfg.threads)
    torch.set_flush_denormal(True)  # denormal weights (AWAC's weight decay) make CPU matmuls ~20x slower
    out = Path(cfg.output)
    out.mkdir(parents=True, exist_ok=True)
    (out / "train_config.json").write_text(json.dumps(cfg.to_dict(), indent=2))

    with contextlib.ExitStack() as stack:  # closes the learner and the envs however the run ends
        # a learner process starts now, beside the envs
        learner = make_learner(cfg.learner, cfg.method, cfg.device, threads, cfg.learner_lag)
        stack.callback(learner.close)
        processes = cfg.num_envs > 1 if cfg.env_processes is None else cfg.env_processes
        envs = make_envs(cfg, cfg.num_envs, processes=processes, autoreset=True)
        stack.callback(envs.close)
        in_process = not hasattr(envs, "step_async")
        n_eval = max(1, min(cfg.eval_envs, cfg.eval_episodes))
        eval_envs = make_envs(cfg, n_eval, processes=n_eval > 1, autoreset=False)
        stack.callback(eval_envs.close)
        clip = clip_encoder(cfg)
        train_obs, eval_obs = policy_observation(cfg, clip), policy_observation(cfg, clip)
        obs_dim, action_dim, names = obs_layout(cfg, envs)
        run = Run(cfg, obs_dim, action_dim, names)

        # 1. demonstrations and offline steps (or the state of an interrupted run)
        resumed = cfg.resume and run.restore()
        if not resumed:
            for stale in (METRICS_JSONL, METRICS_CSV):
                (out / stale).unlink(missing_ok=True)
            if run.method.uses_demos:
                load_demos(run)
            pretrain(run)
            for _ in tqdm(range(run.method.offline_steps), desc=f"{cfg.method.name} offline", unit="upd",
                          dynamic_ncols=True, disable=not run.method.offline_steps):
                run.update(offline=True)
        elif run.method.uses_demos and (run.needs_demos or not run.method.demos_in_agent_buffer):
            load_demos(run)  # demos the checkpoint did not save: a separate demo buffer, or a too large agent buffer
        last = out / "checkpoints" / "last"
        if resumed and run.step >= cfg.steps:
            log.warning("%s already reached %d steps; nothing to train", out, run.step)
            return last.resolve()

        every, n_updates = run.method.schedule
        raw, _ = envs.reset(seed=_episode_seeds(cfg, run.step))
        obs = train_obs.reset(raw)
        bar = tqdm(total=cfg.steps, initial=run.step, unit="step", desc=cfg.method.name, dynamic_ncols=True)
        episodes = successes = ik_fallbacks = 0
        t0, steps0 = time.perf_counter(), run.step
        timing = Counter()  # seconds per phase
        next_eval = (run.step // cfg.eval_every + 1) * cfg.eval_every
        metrics: dict = {}
        ckpt = last
        learner.attach(run.agent)
        numpy_actor = NumpyActor.of(learner.acting_actor)  # None on CUDA: the torch path acts there
        log.warning("%s: %s; learner %s with %d torch thread%s, %d env%s (%s), %d eval processes", cfg.method.name,
                    run.method.describe(), learner.where, threads, "s" if threads > 1 else "", cfg.num_envs,
                    "s" if cfg.num_envs > 1 else "", "worker processes" if processes else "in the loop's process",
                    n_eval if n_eval > 1 else 0)
        try:
            while run.step < cfg.steps:
                # 2. act, simulate (while updating), store
                tic = time.perf_counter()
                if run.step < cfg.method.learning_starts:
                    actions = np.random.default_rng(cfg.seed + run.step).uniform(-1, 1, (cfg.num_envs, action_dim))
                elif numpy_actor is not None:
                    actions = numpy_actor.sample(obs, run.act_rng)
                else:
                    actions = run.agent.act(torch.from_numpy(obs), actor=learner.acting_actor,
                                            generator=run.act_rng).cpu().numpy()
                actions = actions.astype(np.float32, copy=False)
                if on_step is not None:
                    on_step(actions)
                if not in_process:
                    envs.step_async(actions)
                tac = time.perf_counter()
                timing["act"] += tac - tic
                due = (run.step + cfg.num_envs) // every - run.step // every
                if due and run.step >= cfg.method.learning_starts and len(run.buffer) >= cfg.method.batch_size:
                    learner.submit([run.sample() for _ in range(due * n_updates)])
                tic = time.perf_counter()
                timing["update"] += tic - tac
                raw, rewards, terms, truncs, infos = envs.step(actions) if in_process else envs.step_wait()
                tac = time.perf_counter()
                timing["env_wait"] += tac - tic
                done = terms | truncs
                if "ik_fallback" in infos:
                    ik_fallbacks += int(np.sum(infos["ik_fallback"]))
                next_obs, final = train_obs.step(raw, done, infos.get("final_obs") if done.any() else None)
                real_next = next_obs
                keep = np.ones(cfg.num_envs, dtype=bool)
                if done.any():
                    real_next = next_obs.copy()
                    real_next[done] = final
                    causes = _final_flags(infos, "cause", cfg.num_envs, "")
                    # sim_unstable: MuJoCo reset the state; no_reachable_grasp: nothing was simulated
                    keep &= ~np.isin(causes, UNLEARNABLE_CAUSES)
                    episodes += int(done.sum())
                    successes += int((_final_flags(infos, "is_success", cfg.num_envs, False) & done).sum())
                rows = (obs, actions, rewards.astype(np.float32), real_next, terms, truncs)
                run.buffer.add_batch(*(rows if keep.all() else (x[keep] for x in rows)))
                obs = next_obs
                run.step += cfg.num_envs
                timing["store"] += time.perf_counter() - tac
                bar.update(cfg.num_envs)
                sps = (run.step - steps0) / max(time.perf_counter() - t0, 1e-9)
                bar.set_postfix(sps=f"{sps:.0f}", eps=episodes, success=f"{successes}/{episodes}", refresh=False)

                # 3. evaluate, record, checkpoint
                if run.step >= next_eval or run.step >= cfg.steps:
                    tic = time.perf_counter()
                    learner.sync(full=True)  # evaluate and save the learner's current state
                    timing["update_wait"] += time.perf_counter() - tic
                    metrics = learner.metrics
                    tic = time.perf_counter()
                    final = run.step >= cfg.steps
                    record = cfg.is_grasp_env and (cfg.eval_videos == "all" or (cfg.eval_videos == "final" and final))
                    ev = evaluate_policy(run.agent, eval_envs, cfg.eval_episodes, eval_obs, record=record)
                    videos = evaluation_videos(ev, cfg.object, cfg.generator, cfg.max_episode_steps,
                                               out / ".videos", rotation=cfg.rotation,
                                               object_mass=cfg.object_mass) if record else None
                    timing["eval"] += time.perf_counter() - tic
                    row = {"step": run.step, "updates": run.agent.num_updates, "success_rate": ev.success_rate,
                           "ci_low": ev.ci_low, "ci_high": ev.ci_high, "mean_length": ev.mean_length,
                           "mean_steps_to_success": ev.mean_steps_to_success, "eval_return": ev.mean_return,
                           "train_episodes": episodes, "train_success": successes / max(episodes, 1),
                           "eval_causes": causes_text(ev.outcomes),
                           "eval_states": states_text(ev.outcomes),
                           "steps_per_s": sps,
                           "ik_fallback_rate": ik_fallbacks / max(run.step - steps0, 1),
                           "wall_s": time.perf_counter() - t0, "alpha": run.agent.alpha,
                           **{f"time_{k}_s": v for k, v in timing.items()}, "time_learner_busy_s": learner.busy_s,
                           **_reset_counts(envs),
                           **{k: float(v) for k, v in dict(metrics).items()}}
                    run.record(row, _title(cfg))
                    bar.write(f"step {run.step}: eval success {ev.success_rate:.2f} [{ev.ci_low:.2f}, {ev.ci_high:.2f}]"
                              f" over {ev.episodes}, mean length {ev.mean_length:.0f}, {sps:.0f} steps/s")
                    ckpt = run.save(ev.to_dict(), videos)
                    next_eval += cfg.eval_every
                    if run.step < cfg.steps:  # restart the episodes from seeds, as a resume from this checkpoint does
                        raw, _ = envs.reset(seed=_episode_seeds(cfg, run.step))
                        obs = train_obs.reset(raw)
        except NonFiniteLossError as exc:
            raise NonFiniteLossError(exc.losses, exc.update) from None
        finally:
            bar.close()
        return ckpt
