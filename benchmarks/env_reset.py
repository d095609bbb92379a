"""Env reset cost per grasp generator, before and after the reset speed-ups, on the same seeds, interleaved.

``before`` is, by default, the code as committed at ``--baseline-rev`` (7b75afd, before the speed-ups: two render
passes for the generators' depth and segmentation, mink's QP for every IK iteration, the env's reset IK solved
again after the generator's check, the whole depth image converted for the cloud), exported from git and run in
a subprocess; ``after`` is this checkout, also in a subprocess, the two alternating over ``--rounds`` rounds. With
``--baseline flags`` (or when git cannot show the revision) ``before`` is this checkout with the switches of the
old path (``ICubGraspEnv.one_pass_render``, ``reuse_check_ik``, ``ArmIK.fast_qp`` off), in one process.

A reset's time is the mean over the seeds, the best round is reported, in wall time and in CPU time of the process
(which counts llvmpipe's render threads and which a busy shared machine disturbs less). ``solve_reset`` counts the
IK's reset-mode solves per reset (reachability checks and the env's own), ``QP it`` their QP iterations.
``identical``: the two give the same resets bit for bit (object pose, grasp proposal, qpos, ctrl, IK warm start).

    MUJOCO_GL=egl OMP_NUM_THREADS=1 .venv/bin/python benchmarks/env_reset.py
    MUJOCO_GL=egl OMP_NUM_THREADS=1 .venv/bin/python benchmarks/env_reset.py --generators superquadric --seeds 20
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SNAPSHOT = ("object_init_pose", "position", "rotation", "score", "object_center", "qpos", "ctrl", "ik_qpos")


def make_env(obj: str, generator: str, old_flags: bool = False):  # noqa: ANN201
    from envs import ICubGraspEnv

    env = ICubGraspEnv(object=obj, grasp_generator=generator)
    if old_flags:
        env.one_pass_render = False
        env.reuse_check_ik = False
        env.ik.fast_qp = False
    env.reset(seed=10_000)  # warm up the renderer
    return env


def run_seeds(env, seeds: list[int]) -> tuple[float, float, list[list[np.ndarray]], list[int]]:  # noqa: ANN001
    """Wall and CPU time per reset [s], the resets' snapshots, and [solve_reset calls, QP iterations]."""
    env.ik.reset_stats()
    snaps = []
    wall, cpu = time.perf_counter(), time.process_time()
    for seed in seeds:
        _, info = env.reset(seed=seed)
        p = env.proposal
        snaps.append([info["object_init_pose"], p.position, p.rotation, np.array(p.score), p.object_center,
                      env.data.qpos.copy(), env.data.ctrl.copy(), env.ik.qpos])
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    st = env.ik.stats
    return wall / len(seeds), cpu / len(seeds), snaps, [st.resets, st.reset_qp_iterations]


def worker(cases: list[tuple[str, str]], seeds: list[int], out: Path) -> None:
    """One round over the cases with whatever ``envs`` imports; times to ``out``.json, snapshots to ``out``.npz."""
    times, arrays = {}, {}
    for generator, obj in cases:
        env = make_env(obj, generator)
        try:
            wall, cpu, snaps, counts = run_seeds(env, seeds)
        finally:
            env.close()
        key = f"{generator}|{obj}"
        times[key] = [wall, cpu, *counts]
        for i, snap in enumerate(snaps):
            for name, value in zip(SNAPSHOT, snap, strict=True):
                arrays[f"{key}|{i}|{name}"] = value
    out.with_suffix(".json").write_text(json.dumps(times))
    np.savez(out.with_suffix(".npz"), **arrays)


def export_revision(rev: str, dest: Path) -> bool:
    """The ``envs`` package as committed at ``rev``, unpacked into ``dest``; False when git cannot show it."""
    try:
        archive = subprocess.run(["git", "archive", rev, "envs"], cwd=ROOT, check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True, capture_output=True)
    except (OSError, subprocess.CalledProcessError) as exc:
        print(f"baseline {rev}: not available ({exc}); comparing against the old-path switches instead")
        return False
    return True


def run_worker(pythonpath: Path, cases: list[tuple[str, str]], seeds: list[int], out: Path) -> tuple[dict, dict]:
    env = {**os.environ, "PYTHONPATH": str(pythonpath)}
    cmd = [sys.executable, __file__, "--worker", str(out), "--cases", json.dumps(cases),
           "--seeds", str(len(seeds))]
    subprocess.run(cmd, cwd=ROOT, env=env, check=True)
    with np.load(out.with_suffix(".npz")) as npz:
        arrays = dict(npz)
    return json.loads(out.with_suffix(".json").read_text()), arrays


def compare_revision(rev: str, cases: list[tuple[str, str]], seeds: list[int], rounds: int) -> dict | None:
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "baseline"
        base.mkdir()
        if not export_revision(rev, base):
            return None
        best: dict[str, dict[str, list[float]]] = {"before": {}, "after": {}}
        arrays: dict[str, dict] = {}
        for r in range(rounds):
            for path in (("before", "after") if r % 2 == 0 else ("after", "before")):
                times, arrays[path] = run_worker(base if path == "before" else ROOT, cases, seeds,
                                                 Path(tmp) / f"{path}{r}")
                for key, (wall, cpu, *counts) in times.items():
                    old = best[path].get(key, [np.inf, np.inf, *counts])
                    best[path][key] = [min(old[0], wall), min(old[1], cpu), *counts]
    identical = {}
    for key in best["after"]:
        names = [k for k in arrays["after"] if k.startswith(key + "|")]
        identical[key] = all(np.array_equal(arrays["before"][k], arrays["after"][k]) for k in names)
    return {"best": best, "identical": identical}


def compare_flags(cases: list[tuple[str, str]], seeds: list[int], rounds: int) -> dict:
    best: dict[str, dict[str, list[float]]] = {"before": {}, "after": {}}
    identical = {}
    for generator, obj in cases:
        key = f"{generator}|{obj}"
        envs = {"before": make_env(obj, generator, old_flags=True), "after": make_env(obj, generator)}
        snaps = {}
        try:
            for r in range(rounds):
                for path in (("before", "after") if r % 2 == 0 else ("after", "before")):
                    wall, cpu, snaps[path], counts = run_seeds(envs[path], seeds)
                    old = best[path].get(key, [np.inf, np.inf, *counts])
                    best[path][key] = [min(old[0], wall), min(old[1], cpu), *counts]
        finally:
            for env in envs.values():
                env.close()
        identical[key] = all(np.array_equal(a, b) for sa, sb in zip(snaps["before"], snaps["after"], strict=True)
                             for a, b in zip(sa, sb, strict=True))
    return {"best": best, "identical": identical}


def report(res: dict, cases: list[tuple[str, str]], n: int, what: str) -> None:
    print(f"ms per reset, best of the rounds of {n} seeded resets; before = {what}, after = this checkout")
    print(f"{'generator':13s} {'object':20s} {'wall bef':>9s} {'wall aft':>9s} {'ratio':>6s} {'CPU bef':>8s} "
          f"{'CPU aft':>8s} {'ratio':>6s} {'solve_reset/reset':>18s} {'QP it/reset':>12s}  identical")
    generators = list(dict.fromkeys(g for g, _ in cases))
    for generator in generators:
        keys = [f"{g}|{o}" for g, o in cases if g == generator]
        for key in keys:
            (wb, cb, sb, qb), (wa, ca, sa, qa) = res["best"]["before"][key], res["best"]["after"][key]
            print(f"{generator:13s} {key.split('|')[1]:20s} {1e3 * wb:9.1f} {1e3 * wa:9.1f} {wb / wa:6.2f} "
                  f"{1e3 * cb:8.1f} {1e3 * ca:8.1f} {cb / ca:6.2f} {f'{sb / n:.1f} -> {sa / n:.1f}':>18s} "
                  f"{f'{qb / n:.0f} -> {qa / n:.0f}':>12s}  {'yes' if res['identical'][key] else 'NO'}")
        wb, cb = (np.mean([res["best"]["before"][k][i] for k in keys]) for i in (0, 1))
        wa, ca = (np.mean([res["best"]["after"][k][i] for k in keys]) for i in (0, 1))
        print(f"{generator:13s} {'mean':20s} {1e3 * wb:9.1f} {1e3 * wa:9.1f} {wb / wa:6.2f} {1e3 * cb:8.1f} "
              f"{1e3 * ca:8.1f} {cb / ca:6.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--generators", default="superquadric,vgn,true_pose")
    ap.add_argument("--objects", default="004_sugar_box,006_mustard_bottle,021_bleach_cleanser")
    ap.add_argument("--seeds", type=int, default=10, help="resets per round: seeds 0..N-1")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--baseline", default="rev", choices=("rev", "flags"),
                    help="before = the code at --baseline-rev (subprocess) or the old-path switches (in process)")
    ap.add_argument("--baseline-rev", default="7b75afd")
    ap.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--cases", help=argparse.SUPPRESS)
    args = ap.parse_args()
    seeds = list(range(args.seeds))
    if args.worker is not None:
        worker([tuple(c) for c in json.loads(args.cases)], seeds, args.worker)
        return
    cases = [(g, o) for g in args.generators.split(",") for o in args.objects.split(",")]
    res = compare_revision(args.baseline_rev, cases, seeds, args.rounds) if args.baseline == "rev" else None
    if res is not None:
        report(res, cases, len(seeds), f"the code at {args.baseline_rev}")
    else:
        report(compare_flags(cases, seeds, args.rounds), cases, len(seeds), "the old-path switches")


if __name__ == "__main__":
    main()
