"""Env reset cost per grasp generator: the old reset path against today's, on the same seeds, interleaved.

Both paths produce the same resets (the script checks it: object pose, grasp proposal, post-reset qpos and IK warm
start bit for bit); they differ in how:

- ``old``: ``ICubGraspEnv.one_pass_render = False`` (a depth pass and a segmentation pass for the generators'
  cloud), ``reuse_check_ik = False`` (the env solves the reset IK to the 10 cm pre-grasp again instead of reusing
  the generator's reachability solve of that pose) and ``ArmIK.fast_qp = False`` (mink's ``solve_ik`` for every
  QP iteration instead of ``_QPStep``, its bit-identical reimplementation);
- ``new``: the defaults.

Each round resets an ``old`` and a ``new`` env over the seeds (the order alternating between rounds); a reset's
time is the mean over the seeds, the best round is reported, in wall time and in CPU time of the process (which
counts llvmpipe's render threads and which a busy shared machine disturbs less). ``solve_reset`` counts the IK's
reset-mode solves per reset (reachability checks and the env's own), ``QP it`` their QP iterations.

    MUJOCO_GL=egl OMP_NUM_THREADS=1 .venv/bin/python benchmarks/env_reset.py
    MUJOCO_GL=egl OMP_NUM_THREADS=1 .venv/bin/python benchmarks/env_reset.py --generators superquadric --seeds 20
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from envs import ICubGraspEnv


def make_env(obj: str, generator: str, path: str) -> ICubGraspEnv:
    env = ICubGraspEnv(object=obj, grasp_generator=generator)
    if path == "old":
        env.one_pass_render = False
        env.reuse_check_ik = False
        env.ik.fast_qp = False
    env.reset(seed=10_000)  # warm up the renderer
    return env


def snapshot(env: ICubGraspEnv, info: dict) -> list[np.ndarray]:
    p = env.proposal
    return [info["object_init_pose"], p.position, p.rotation, np.array(p.score), p.object_center,
            env.data.qpos.copy(), env.data.ctrl.copy(), env.ik.qpos]


def run_seeds(env: ICubGraspEnv, seeds: list[int]) -> tuple[float, float, list, tuple[int, int]]:
    """Wall and CPU time per reset [s], the resets' snapshots, and (solve_reset calls, QP iterations)."""
    env.ik.reset_stats()
    snaps = []
    wall, cpu = time.perf_counter(), time.process_time()
    for seed in seeds:
        _, info = env.reset(seed=seed)
        snaps.append(snapshot(env, info))
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    st = env.ik.stats
    return wall / len(seeds), cpu / len(seeds), snaps, (st.resets, st.reset_qp_iterations)


def bench(obj: str, generator: str, seeds: list[int], rounds: int) -> dict:
    envs = {path: make_env(obj, generator, path) for path in ("old", "new")}
    best = {path: [np.inf, np.inf] for path in envs}
    snaps: dict[str, list] = {}
    counts: dict[str, tuple[int, int]] = {}
    try:
        for r in range(rounds):
            for path in (("old", "new") if r % 2 == 0 else ("new", "old")):
                wall, cpu, snaps[path], counts[path] = run_seeds(envs[path], seeds)
                best[path] = [min(best[path][0], wall), min(best[path][1], cpu)]
    finally:
        for env in envs.values():
            env.close()
    identical = all(np.array_equal(a, b) for sa, sb in zip(snaps["old"], snaps["new"], strict=True)
                    for a, b in zip(sa, sb, strict=True))
    return {"best": best, "counts": counts, "identical": identical}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--generators", default="superquadric,vgn,true_pose")
    ap.add_argument("--objects", default="004_sugar_box,006_mustard_bottle,021_bleach_cleanser")
    ap.add_argument("--seeds", type=int, default=10, help="resets per round: seeds 0..N-1")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    seeds = list(range(args.seeds))
    print(f"ms per reset, best of {args.rounds} rounds of {args.seeds} seeded resets (old = two render passes, "
          "mink QP, reset IK solved again; new = today's)")
    print(f"{'generator':13s} {'object':20s} {'wall old':>9s} {'wall new':>9s} {'ratio':>6s} {'CPU old':>8s} "
          f"{'CPU new':>8s} {'ratio':>6s} {'solve_reset/reset':>18s} {'QP it/reset':>12s}  identical")
    for generator in args.generators.split(","):
        totals = {"old": np.zeros(2), "new": np.zeros(2)}
        objects = args.objects.split(",")
        for obj in objects:
            res = bench(obj, generator, seeds, args.rounds)
            (wo, co), (wn, cn) = res["best"]["old"], res["best"]["new"]
            totals["old"] += (wo, co)
            totals["new"] += (wn, cn)
            (so, qo), (sn, qn) = res["counts"]["old"], res["counts"]["new"]
            n = len(seeds)
            print(f"{generator:13s} {obj:20s} {1e3 * wo:9.1f} {1e3 * wn:9.1f} {wo / wn:6.2f} {1e3 * co:8.1f} "
                  f"{1e3 * cn:8.1f} {co / cn:6.2f} {f'{so / n:.1f} -> {sn / n:.1f}':>18s} "
                  f"{f'{qo / n:.0f} -> {qn / n:.0f}':>12s}  {'yes' if res['identical'] else 'NO'}")
        (wo, co), (wn, cn) = totals["old"] / len(objects), totals["new"] / len(objects)
        print(f"{generator:13s} {'mean':20s} {1e3 * wo:9.1f} {1e3 * wn:9.1f} {wo / wn:6.2f} {1e3 * co:8.1f} "
              f"{1e3 * cn:8.1f} {co / cn:6.2f}")


if __name__ == "__main__":
    main()
