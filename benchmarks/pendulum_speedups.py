"""Learning check of the update speed-ups: SAC on Pendulum-v1 with and without them, same seeds, same steps.

Each variant trains SAC from scratch (2 x 256 ReLU nets, batch 256, one gradient step per env step after 500
uniformly random steps, lr 1e-3 as in the RL-zoo Pendulum setting) and evaluates the deterministic policy
(``--eval-episodes`` episodes) every ``--eval-every`` steps. Variants (``--variants``):

- ``fp32``: the reference update (eager, fp32 matmuls);
- ``bf16``: ``matmul_precision="bf16"``.

``--obs-embed N`` feeds the agent a fixed random N-d embedding of Pendulum's 3-d observation (orthonormal columns,
scaled to keep the per-coordinate magnitude): with N >= 64 the first layers also run in bf16, as they do at the
paper's 2583-d observation.

The speed-ups must not change learning: the final returns of every variant should look like ``fp32``'s (SAC reaches
about -200 within ~10k steps; a random policy scores about -1200). Prints one line per run and a summary table.

    PYTHONPATH=. .venv/bin/python benchmarks/pendulum_speedups.py          # 3 seeds x 2 variants x 10k steps
    PYTHONPATH=. .venv/bin/python benchmarks/pendulum_speedups.py --steps 3000 --seeds 0 --variants fp32 bf16

(``PYTHONPATH=.`` makes a checkout's ``gpayn_policies`` win over an editable install of another one; the first
line printed names the package used.)
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np
import torch

import gpayn_policies
from gpayn_policies.agent import SACAgent
from gpayn_policies.buffer import ReplayBuffer
from gpayn_policies.config import SACConfig
from gpayn_policies.networks import native_bf16, resolve_precision

VARIANTS = {
    "fp32": {},
    "bf16": {"matmul_precision": "bf16"},
}
LEARNING_STARTS = 500
MAX_TORQUE = 2.0  # Pendulum-v1 actions are in [-2, 2]; the agent acts in [-1, 1]


def obs_embedding(dim: int) -> np.ndarray | None:
    """None (``dim`` 0: the raw 3-d observation) or a fixed (dim, 3) matrix with orthonormal columns * sqrt(dim / 3)."""
    if dim == 0:
        return None
    q, _ = np.linalg.qr(np.random.default_rng(1234).standard_normal((dim, 3)))
    return (q * np.sqrt(dim / 3.0)).astype(np.float32)


def embed(embedding: np.ndarray | None, obs: np.ndarray) -> np.ndarray:
    obs = np.asarray(obs, dtype=np.float32)
    return obs if embedding is None else embedding @ obs


def evaluate(agent: SACAgent, episodes: int, seed: int, embedding: np.ndarray | None = None) -> float:
    """Mean undiscounted return of ``episodes`` deterministic episodes (fixed reset seeds)."""
    env = gym.make("Pendulum-v1")
    returns = []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        total, done = 0.0, False
        while not done:
            action = agent.act(torch.as_tensor(embed(embedding, obs)), deterministic=True).numpy()
            obs, reward, terminated, truncated, _ = env.step(MAX_TORQUE * action)
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    env.close()
    return float(np.mean(returns))


def train(variant: str, seed: int, args: argparse.Namespace) -> dict[str, object]:
    """One SAC run; returns its evaluation curve and timings."""
    torch.manual_seed(seed)
    cfg = SACConfig(hidden_sizes=(256, 256), batch_size=256, buffer_size=args.steps, target_entropy=None,
                    actor_lr=1e-3, critic_lr=1e-3, alpha_lr=1e-3, **VARIANTS[variant])
    env = gym.make("Pendulum-v1")
    embedding = obs_embedding(args.obs_embed)
    obs_dim = env.observation_space.shape[0] if embedding is None else embedding.shape[0]
    action_dim = env.action_space.shape[0]
    agent = SACAgent(obs_dim, action_dim, cfg, seed=seed)
    buffer = ReplayBuffer(args.steps, obs_dim, action_dim)
    sample_rng = torch.Generator().manual_seed(seed + 123)
    random_actions = np.random.default_rng(seed)

    obs, _ = env.reset(seed=seed)
    curve: list[tuple[int, float]] = []
    update_time, first_update_s, updates = 0.0, 0.0, 0
    start = time.perf_counter()
    for step in range(1, args.steps + 1):
        if step <= LEARNING_STARTS:
            action = random_actions.uniform(-1.0, 1.0, action_dim).astype(np.float32)
        else:
            action = agent.act(torch.as_tensor(embed(embedding, obs))).numpy()
        next_obs, reward, terminated, truncated, _ = env.step(MAX_TORQUE * action)
        buffer.add(embed(embedding, obs), action, reward, embed(embedding, next_obs), terminated, truncated)
        obs = next_obs
        if terminated or truncated:
            obs, _ = env.reset()
        if step > LEARNING_STARTS:
            t = time.perf_counter()
            agent.update(buffer.sample(cfg.batch_size, sample_rng))
            elapsed = time.perf_counter() - t
            if updates == 0:
                first_update_s = elapsed  # includes torch.compile's compilation
            else:
                update_time += elapsed
            updates += 1
        if step % args.eval_every == 0 or step == args.steps:
            curve.append((step, evaluate(agent, args.eval_episodes, seed=10_000 + seed, embedding=embedding)))
    env.close()
    return {
        "curve": curve,
        "ms_per_update": 1e3 * update_time / max(updates - 1, 1),
        "first_update_s": first_update_s,
        "wall_s": time.perf_counter() - start,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10_000, help="env steps per run (1 update per step after 500)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--eval-every", type=int, default=2000)
    parser.add_argument("--eval-episodes", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1, help="torch.set_num_threads")
    parser.add_argument("--obs-embed", type=int, default=0,
                        help="observe a fixed random N-d embedding of the 3-d observation (0: the raw observation)")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, threads {torch.get_num_threads()}, steps {args.steps}, seeds {args.seeds}, "
          f"obs embedding {args.obs_embed or 'none'}, gpayn_policies from {gpayn_policies.__path__[0]}")

    finals: dict[str, list[float]] = {v: [] for v in args.variants}
    speed: dict[str, list[float]] = {v: [] for v in args.variants}
    for seed in args.seeds:
        for variant in args.variants:
            run = train(variant, seed, args)
            curve = " ".join(f"{s}:{r:.0f}" for s, r in run["curve"])
            print(f"{variant:14s} seed {seed}: final {run['curve'][-1][1]:8.1f} | curve {curve} | "
                  f"{run['ms_per_update']:.2f} ms/update (first update {run['first_update_s']:.1f} s), "
                  f"{run['wall_s']:.0f} s", flush=True)
            finals[variant].append(run["curve"][-1][1])
            speed[variant].append(run["ms_per_update"])
    native = native_bf16("cpu")
    print(f"\nvariant         final return per seed              mean     ms/update   (native bf16 on this cpu: "
          f"{'yes' if native else 'no'}; training's auto picks {resolve_precision('auto', 'cpu')})")
    for variant in args.variants:
        per_seed = " ".join(f"{r:8.1f}" for r in finals[variant])
        emulated = VARIANTS[variant].get("matmul_precision") == "bf16" and not native
        note = "   emulated bf16: not a speed result" if emulated else ""
        print(f"{variant:14s} {per_seed:34s} {statistics.mean(finals[variant]):8.1f}  "
              f"{statistics.median(speed[variant]):8.2f}{note}")


if __name__ == "__main__":
    main()
