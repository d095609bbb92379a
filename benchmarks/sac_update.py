"""Gradient updates per second: gpayn ``SACAgent.update`` vs Stable-Baselines3 ``SAC.train`` with the same networks.

Both sides sample a batch from a replay buffer of random transitions and run one full SAC gradient step (alpha,
twin critic, actor, Polyak) per update. Timing blocks of the runners alternate and the median block rate is
reported (and the median of per-round ratios), which keeps slow phases of a shared machine from favouring one side.

Sizes (``--dims``):

- ``paper`` (default): obs 2583 (G-PAYN vision observation), action 15, 2 x 1024 ReLU MLPs, batch 256;
- ``cpu``: the CPU budget's sizes, obs 42 (the Markov state), action 15, 2 x 256, batch 256, one thread unless
  ``--threads``.

Our runners: ``ours`` is the reference update (fp32, eager: the "before"); ``ours_fast`` adds the update speed-ups
(``--fast``, default ``matmul_precision="auto"``: the "after"; ``--fast compile``: ``torch.compile``d networks).
``ours_pre`` (skip with ``--no-pre-update-variant``; off by default at ``--dims cpu``) is the fp32 reference with
``actor_uses_updated_critic=False``. The last line is ``ratio X.XX (precision P, native bf16 yes|no)``: ours_fast /
SB3 on the first device, at the precision ``auto`` picks there (never an emulated-precision figure).

    PYTHONPATH=. .venv/bin/python benchmarks/sac_update.py                 # paper sizes, CPU (+ CUDA when available)
    PYTHONPATH=. .venv/bin/python benchmarks/sac_update.py --dims cpu      # CPU budget: ms per update before/after
    PYTHONPATH=. .venv/bin/python benchmarks/sac_update.py --obs-dim 560 --threads 1 --devices cpu

(``PYTHONPATH=.`` makes this checkout's ``gpayn_policies`` win over an editable install of another checkout.)
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.logger import configure

import gpayn_policies
from gpayn_policies.agent import SACAgent
from gpayn_policies.buffer import ReplayBuffer
from gpayn_policies.config import SACConfig
from gpayn_policies.networks import native_bf16, resolve_precision


class _SpacesOnly(gym.Env):
    """Just the spaces SB3 needs to build its SAC; never stepped."""

    def __init__(self, obs_dim: int, action_dim: int) -> None:
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (action_dim,), np.float32)


def _random_rows(n: int, obs_dim: int, action_dim: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {
        "obs": rng.standard_normal((n, obs_dim), dtype=np.float32),
        "next_obs": rng.standard_normal((n, obs_dim), dtype=np.float32),
        "action": rng.uniform(-1, 1, (n, action_dim)).astype(np.float32),
        "reward": rng.standard_normal(n, dtype=np.float32),
        "terminated": rng.random(n) < 0.01,
        "truncated": rng.random(n) < 0.01,
    }


FAST = {
    "auto": {"matmul_precision": "auto"},
    "bf16": {"matmul_precision": "bf16"},
    "compile": {},
}
"""The ``--fast`` choices: the config of the ``ours_fast`` runner. ``auto`` (default) is what training picks on this
device: bf16 where it multiplies bf16 natively, else fp32; ``bf16`` forces it (emulated, and slower, on CPUs without
bf16 units: then the last line refuses to call it the result). ``compile`` keeps the fp32 config and wraps the
actor's forward and both halves of the critic's forward in ``torch.compile`` (inductor: fused elementwise ops and a
compiled backward); it is measured here only, not offered by the agent, because it has not paid for itself (README)."""


def compile_networks(agent: SACAgent) -> None:
    """``torch.compile`` the forward passes every update runs (one graph per input shape, no dynamic shapes)."""
    agent.actor.forward = torch.compile(agent.actor.forward, dynamic=False)
    agent.critic.obs_features = torch.compile(agent.critic.obs_features, dynamic=False)
    agent.critic.q_from_features = torch.compile(agent.critic.q_from_features, dynamic=False)
    agent.critic_target.obs_features = torch.compile(agent.critic_target.obs_features, dynamic=False)
    agent.critic_target.q_from_features = torch.compile(agent.critic_target.q_from_features, dynamic=False)


DIMS = {"paper": (2583, 15, [1024, 1024]), "cpu": (42, 15, [256, 256])}


def build_ours(args: argparse.Namespace, device: str, rows: dict[str, np.ndarray], compiled: bool = False,
               **overrides):
    cfg = SACConfig(hidden_sizes=tuple(args.hidden), batch_size=args.batch, buffer_size=args.buffer_rows,
                    target_entropy=-float(args.action_dim), **overrides)
    agent = SACAgent(args.obs_dim, args.action_dim, cfg, device=device, seed=0)
    if compiled:
        compile_networks(agent)
    buffer = ReplayBuffer(args.buffer_rows, args.obs_dim, args.action_dim, device=device)
    buffer.add_batch(rows["obs"], rows["action"], rows["reward"], rows["next_obs"], rows["terminated"],
                     rows["truncated"])
    generator = torch.Generator(device).manual_seed(0)

    def run(n: int) -> None:
        for _ in range(n):
            agent.update(buffer.sample(args.batch, generator))

    return run


def build_sb3(args: argparse.Namespace, device: str, rows: dict[str, np.ndarray]):
    model = SAC(
        "MlpPolicy", _SpacesOnly(args.obs_dim, args.action_dim), learning_rate=3e-4, buffer_size=args.buffer_rows,
        learning_starts=0, batch_size=args.batch, tau=0.005, gamma=0.99, train_freq=1, gradient_steps=1,
        target_entropy=-float(args.action_dim), policy_kwargs={"net_arch": list(args.hidden)}, device=device, seed=0,
    )
    model.set_logger(configure(folder=None, format_strings=[]))
    buf = model.replay_buffer
    buf.observations[:, 0] = rows["obs"]
    buf.next_observations[:, 0] = rows["next_obs"]
    buf.actions[:, 0] = rows["action"]
    buf.rewards[:, 0] = rows["reward"]
    buf.dones[:, 0] = rows["terminated"] | rows["truncated"]
    buf.timeouts[:, 0] = rows["truncated"] & ~rows["terminated"]
    buf.full, buf.pos = True, 0

    def run(n: int) -> None:
        model.train(gradient_steps=n, batch_size=args.batch)

    return run


def _sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


LABELS = {
    "ours": "ours (reference: fp32, eager)",
    "ours_fast": "ours + speed-ups",
    "ours_pre": "ours (actor_uses_updated_critic=False)",
    "sb3": "SB3 SAC.train",
}


def measure(args: argparse.Namespace, device: str) -> dict[str, float]:
    """Per runner: median updates/s over ``args.repeats`` rounds; each round times every runner once, in turn.

    Returns the median per-round ratio to SB3 for each of ours (wall clock). Process CPU time is reported too: on a
    shared machine it tracks what a dedicated one would show better than wall time does.
    """
    rows = _random_rows(args.buffer_rows, args.obs_dim, args.action_dim, seed=0)
    fast = build_ours(args, device, rows, compiled=args.fast == "compile", **FAST[args.fast])
    runners = {"ours": build_ours(args, device, rows), "ours_fast": fast,
               "sb3": build_sb3(args, device, rows)}
    if args.pre_update_variant:
        runners["ours_pre"] = build_ours(args, device, rows, actor_uses_updated_critic=False)
    labels = LABELS | {"ours_fast": f"ours + {args.fast}"}
    wall: dict[str, list[float]] = {name: [] for name in runners}
    cpu: dict[str, list[float]] = {name: [] for name in runners}
    for name, run in runners.items():  # warm-up: allocator, kernels, Adam state, torch.compile
        start = time.perf_counter()
        run(args.warmup)
        if name == "ours_fast":
            print(f"[{device}] {labels[name]}: warm-up ({args.warmup} updates, incl. compilation) "
                  f"{time.perf_counter() - start:.1f} s")
    _sync(device)
    for _ in range(args.repeats):
        for name, run in runners.items():
            start, start_cpu = time.perf_counter(), time.process_time()
            run(args.updates)
            _sync(device)
            wall[name].append(args.updates / (time.perf_counter() - start))
            cpu[name].append(args.updates / (time.process_time() - start_cpu))
    ratios = {}
    for name in runners:
        blocks = ", ".join(f"{x:.2f}" for x in wall[name])
        rate = statistics.median(wall[name])
        print(f"[{device}] {labels[name]:40s} {rate:8.2f} updates/s wall ({1e3 / rate:7.2f} ms/update), "
              f"{statistics.median(cpu[name]):8.2f} per CPU-second  (wall blocks: {blocks})")
    for name in (n for n in runners if n != "sb3"):
        ratios[name] = statistics.median(a / b for a, b in zip(wall[name], wall["sb3"], strict=True))
        cpu_ratio = statistics.median(a / b for a, b in zip(cpu[name], cpu["sb3"], strict=True))
        print(f"[{device}] {labels[name]} / SB3 = {ratios[name]:.2f} wall, {cpu_ratio:.2f} CPU time "
              "(median of per-round ratios)")
    before, after = 1e3 / statistics.median(wall["ours"]), 1e3 / statistics.median(wall["ours_fast"])
    speedup = statistics.median(a / b for a, b in zip(wall["ours_fast"], wall["ours"], strict=True))
    cpu_speedup = statistics.median(a / b for a, b in zip(cpu["ours_fast"], cpu["ours"], strict=True))
    print(f"[{device}] before (reference) {before:.2f} ms/update, after ({args.fast}) {after:.2f} ms/update: "
          f"{speedup:.2f}x wall, {cpu_speedup:.2f}x CPU time (median of per-round ratios)")
    return ratios


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dims", choices=list(DIMS), default="paper",
                        help="paper: obs 2583, 2 x 1024; cpu: the CPU budget's obs 42, 2 x 256, one thread")
    parser.add_argument("--obs-dim", type=int, default=None, help="observation size (overrides --dims)")
    parser.add_argument("--action-dim", type=int, default=None)
    parser.add_argument("--hidden", type=int, nargs="+", default=None)
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--buffer-rows", type=int, default=20_000, help="random transitions in both buffers")
    parser.add_argument("--updates", type=int, default=None, help="updates per timing block (4 paper, 40 cpu)")
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=8, help="rounds; each times every runner once")
    parser.add_argument("--threads", type=int, default=None,
                        help="torch.set_num_threads for all runners (default: 1 at --dims cpu, else torch's)")
    parser.add_argument("--devices", nargs="+", default=None, help="default: cpu, plus cuda when available")
    parser.add_argument("--fast", choices=list(FAST), default="auto",
                        help="speed-ups of ours_fast: auto (the precision training picks here; default), bf16, compile")
    parser.add_argument("--pre-update-variant", dest="pre_update_variant", action="store_true", default=None,
                        help="also time the fp32 actor_uses_updated_critic=False variant (default at paper dims)")
    parser.add_argument("--no-pre-update-variant", dest="pre_update_variant", action="store_false",
                        help="skip timing the actor_uses_updated_critic=False variant")
    args = parser.parse_args(argv)
    obs_dim, action_dim, hidden = DIMS[args.dims]
    args.obs_dim = args.obs_dim or obs_dim
    args.action_dim = args.action_dim or action_dim
    args.hidden = args.hidden or hidden
    args.updates = args.updates or (40 if args.dims == "cpu" else 4)
    if args.pre_update_variant is None:
        args.pre_update_variant = args.dims == "paper"
    threads = args.threads or (1 if args.dims == "cpu" else torch.get_num_threads())

    torch.set_num_threads(threads)
    devices = args.devices or (["cpu", "cuda"] if torch.cuda.is_available() else ["cpu"])
    print(f"torch {torch.__version__}, threads {torch.get_num_threads()}, obs {args.obs_dim}, action "
          f"{args.action_dim}, hidden {args.hidden}, batch {args.batch}, gpayn_policies from "
          f"{gpayn_policies.__path__[0]}")
    results = [measure(args, device) for device in devices]
    first = results[0]
    native = native_bf16(devices[0])
    picked = resolve_precision("auto", devices[0])
    used = {"auto": picked, "bf16": "bf16", "compile": "fp32 compiled"}[args.fast]
    if args.fast == "bf16" and not native:
        print(f"no headline: --fast bf16 is emulated on this {devices[0]} (no native bf16; auto picks {picked}); "
              f"ours + bf16 / SB3 = {first['ours_fast']:.2f}. Rerun with the default --fast auto for the result.")
        return
    print(f"ratio {first['ours_fast']:.2f} (precision {used}, native bf16 {'yes' if native else 'no'})")


if __name__ == "__main__":
    main()
