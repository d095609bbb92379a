"""What prefetched and remembered resets (``envs.fast_resets``) save, on episodes as short as a trained policy's.

A trained CPU-budget policy ends an episode in ~100 steps (a grasp in ~90, a failure a little later), so a run resets
every ~100 steps and a ``superquadric`` reset (~0.5 s) costs as much as the episode's steps. This drives the env for
``--episodes`` episodes of ``--length`` random-action steps each (cut there), interleaving a plain env and one whose
next reset a helper process computes, on the same seeds, checks that both saw the same observations, and prints the
wall time and env steps/s of each. It then replays ``--eval-seeds`` seeded resets twice, as two evaluations of a run
do, with and without the memo. Run:

    .venv/bin/python benchmarks/fast_resets.py [--episodes 30 --length 100 --generator superquadric]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from envs.make import make_env

ENV_ID = "gpayn/ICubGrasp-v0"


def drive(env, episodes: int, length: int, seed: int) -> tuple[float, np.ndarray]:
    """Wall time of ``episodes`` x (reset + ``length`` steps) and a digest of every observation seen."""
    rng = np.random.default_rng(seed)
    digest = np.zeros(4)
    t0 = time.perf_counter()
    obs, _ = env.reset(seed=seed)
    for _ in range(episodes):
        for _ in range(length):
            obs, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 15).astype(np.float32))
            if term or trunc:
                break
        digest += [obs["cartesian"].sum(), obs["joints"].sum(), obs["touch"].sum(), obs["object_center"].sum()]
        obs, _ = env.reset()
        digest += [obs["cartesian"].sum(), obs["joints"].sum(), obs["touch"].sum(), obs["object_center"].sum()]
    return time.perf_counter() - t0, digest


def evaluations(env, seeds: list[int], rounds: int) -> float:
    t0 = time.perf_counter()
    for _ in range(rounds):
        for s in seeds:
            env.reset(seed=s)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--length", type=int, default=100, help="steps per episode (cut there)")
    ap.add_argument("--generator", default="superquadric")
    ap.add_argument("--repeats", type=int, default=2, help="plain/prefetched pairs, interleaved")
    ap.add_argument("--eval-seeds", type=int, default=10)
    args = ap.parse_args()
    kw = {"object": "004_sugar_box", "grasp_generator": args.generator, "max_episode_steps": args.length + 1}
    plain = make_env(ENV_ID, **kw)
    fast = make_env(ENV_ID, prefetch_resets=True, **kw)
    fast.reset(seed=123)  # the helper process has started and imported everything
    steps = args.episodes * args.length
    walls: dict[str, list[float]] = {"plain": [], "prefetched": []}
    for r in range(args.repeats):
        for name, env in (("plain", plain), ("prefetched", fast)):
            wall, digest = drive(env, args.episodes, args.length, seed=1000 + r)
            walls[name].append(wall)
            if name == "plain":
                reference = digest
            elif not np.array_equal(digest, reference):
                raise SystemExit("prefetched episodes differ from the plain ones")
    print(f"{args.generator}, {args.episodes} episodes x {args.length} steps, {args.repeats} interleaved pairs; "
          f"same observations: yes; prefetch counts {dict(fast.stats)}")
    for name, w in walls.items():
        print(f"  {name:10s}: {', '.join(f'{x:.1f}' for x in w)} s = "
              f"{', '.join(f'{steps / x:.0f}' for x in w)} env steps/s")
    print(f"  prefetch speed-up {np.median(walls['plain']) / np.median(walls['prefetched']):.2f}x (medians)")
    fast.close()
    seeds = [1_000_000 + i for i in range(args.eval_seeds)]
    memo = make_env(ENV_ID, memo_resets=True, **kw)
    t_plain = evaluations(plain, seeds, 2)
    t_memo = evaluations(memo, seeds, 2)
    print(f"evaluation resets, {args.eval_seeds} seeds x 2 evaluations: plain {t_plain:.1f} s, remembered "
          f"{t_memo:.1f} s ({t_plain / t_memo:.2f}x; memo {dict(memo.stats)})")


if __name__ == "__main__":
    main()
