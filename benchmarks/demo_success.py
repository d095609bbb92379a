"""Success of the scripted demonstration pipeline per object x grasp generator.

Runs N seeded episodes (seeds 0..N-1, or from ``--seed-base``) per pair and prints success rate, mean episode length
(all / successful), grasp-generator time per call and the failure causes, as a table and as markdown
(``--markdown FILE``).
The objects are the five proxies and the three real YCB meshes shipped under ``assets/objects`` (``*_mesh``); a
reset that finds no reachable grasp counts as a failure with cause ``no_reachable_grasp``.
``--seed-base 1000000`` (``gpayn_policies.evaluation.EVAL_SEED_BASE``) runs the pipeline on the very initial states the
training runs are evaluated on, for a paired comparison; ``--json FILE`` also writes each episode's outcome.

Run: python benchmarks/demo_success.py [--episodes 10] [--generators superquadric,vgn] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

OBJECTS = ("004_sugar_box", "006_mustard_bottle", "010_potted_meat_can", "021_bleach_cleanser", "035_power_drill",
           "004_sugar_box_mesh", "006_mustard_bottle_mesh", "010_potted_meat_can_mesh")


def run_pair(obj: str, generator: str, episodes: int, seed_base: int = 0) -> dict:
    from envs import ICubGraspEnv
    from envs.demonstrator import ScriptedDemonstrator, run_episode

    env = ICubGraspEnv(object=obj, grasp_generator=generator)
    demo = ScriptedDemonstrator()
    lengths, success, causes, gen_times, outcomes = [], [], Counter(), [], []
    t0 = time.perf_counter()
    for seed in range(seed_base, seed_base + episodes):
        steps, reset_info = run_episode(env, demo, seed=seed)
        info = steps[-1][5]
        lengths.append(len(steps))
        success.append(bool(info["is_success"]))
        causes[info["cause"]] += 1
        gen_times.append(reset_info["grasp_time_s"])
        outcomes.append({"seed": seed, "success": success[-1], "cause": str(info["cause"]), "length": len(steps)})
    env.close()
    ok = [n for n, s in zip(lengths, success, strict=True) if s]
    return {"object": obj, "generator": generator, "episodes": episodes, "success": float(np.mean(success)),
            "mean_length": float(np.mean(lengths)), "mean_length_success": float(np.mean(ok)) if ok else float("nan"),
            "gen_time_s": float(np.mean(gen_times)), "causes": dict(causes), "wall_s": time.perf_counter() - t0,
            "outcomes": outcomes}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--objects", default=",".join(OBJECTS))
    ap.add_argument("--generators", default="superquadric,vgn")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed-base", type=int, default=0, help="first episode seed (1000000: the evaluation seeds)")
    ap.add_argument("--markdown", type=Path, default=None)
    ap.add_argument("--json", type=Path, default=None, help="also write the results with every episode's outcome")
    args = ap.parse_args()
    pairs = [(o, g) for g in args.generators.split(",") for o in args.objects.split(",")]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        results = list(pool.map(run_pair, *zip(*pairs, strict=True), [args.episodes] * len(pairs),
                                [args.seed_base] * len(pairs)))
    header = "| generator | object | success | mean length | mean length (successful) | generator s/call | causes |"
    lines = [header, "|---|---|---|---|---|---|---|"]
    for r in results:
        causes = ", ".join(f"{k} {v}" for k, v in sorted(r["causes"].items(), key=lambda kv: str(kv[0])))
        lines.append(f"| {r['generator']} | {r['object']} | {r['success']:.2f} | {r['mean_length']:.0f} | "
                     f"{r['mean_length_success']:.0f} | {r['gen_time_s']:.3f} | {causes} |")
    for g in args.generators.split(","):
        for label, real in (("proxies", False), ("real meshes", True)):
            rates = [r["success"] for r in results if r["generator"] == g and r["object"].endswith("_mesh") == real]
            if rates:
                lines.append(f"| {g} | **mean over {label}** | **{np.mean(rates):.2f}** | | | | |")
    text = "\n".join(lines)
    print(text)
    print(f"episodes per pair: {args.episodes}, seeds {args.seed_base}..{args.seed_base + args.episodes - 1}")
    if args.markdown:
        args.markdown.write_text(text + "\n")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main()
