"""``python -m gpayn_policies.pipeline_eval``: the scripted demo pipeline on the evaluation's own initial states.

The dataset's demo success is measured on the demo seeds (0-39), the runs on the evaluation seeds
(``EVAL_SEED_BASE + k``), and a few evaluation states fail for the pipeline and for every policy alike
(``docs/learning.md`` sections 11 and 17). Running the pipeline once on exactly those states makes the comparison
paired: each state's outcome goes into the pair's ``results.json`` as ``"pipeline": {"states": [1, 0, ...], ...}``
(in the evaluation's order, 1 = success), and the reports show method minus pipeline on the same states
(``gpayn_policies.results.with_pipeline``).

The pipeline is the one that makes the datasets: ``envs.demonstrator`` in a state-mode env with the collection's
episode cap (``envs.constants.MAX_EPISODE_STEPS``; an evaluation's own cap is shorter, the demos need ~610 steps).
A state depends only on object, generator and seed. The entry records what its outcomes depend on (``pipeline_key``:
the states, the cap, the demonstrator's settings and the software); ``experiment`` and this command reuse an entry
only when all of these match, so a new MuJoCo or a new commit reruns it (~2 s per episode on one core).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path

from envs.errors import GpaynError, cli_main


def pipeline_key(obj: str, generator: str, episodes: int, seed_base: int | None = None,
                 object_mass: float | None = None) -> dict:
    """Everything the pipeline's outcomes on the evaluation states depend on (``seed_base`` default: the
    evaluation's); an entry is reused only when it holds the same values."""
    from envs import constants as C
    from envs.demonstrator import DemoConfig
    from gpayn_policies.evaluation import EVAL_SEED_BASE
    from gpayn_policies.provenance import software_versions

    if episodes < 1:
        raise GpaynError(f"--episodes must be >= 1, got {episodes}")
    return {"object": obj, "generator": generator, "object_mass": object_mass,
            "seed_base": EVAL_SEED_BASE if seed_base is None else int(seed_base), "episodes": int(episodes),
            "max_episode_steps": C.MAX_EPISODE_STEPS, "demonstrator": asdict(DemoConfig()),
            "software": software_versions()}


def is_cached(entry: dict | None, key: dict) -> bool:
    """``entry`` (a stored ``"pipeline"``) was made on these states with this software and can be reused."""
    return entry is not None and all(entry.get(k) == v for k, v in key.items()) and \
        len(entry.get("states", [])) == key["episodes"]


def state_seeds(key: dict) -> range:
    """The seeds of the states, in the evaluation's order (``evaluate_policy``: episode k has seed base + k)."""
    return range(key["seed_base"], key["seed_base"] + key["episodes"])


def pipeline_env(key: dict):  # noqa: ANN201 - an ICubGraspEnv
    """The env the collection records demos in (state mode; a state's reset depends on object, generator, seed)."""
    from envs import ICubGraspEnv

    return ICubGraspEnv(object=key["object"], object_mass=key["object_mass"], grasp_generator=key["generator"],
                        obs_mode="state", max_episode_steps=key["max_episode_steps"])


def run_pipeline(key: dict, progress: bool = True) -> dict:
    """The pipeline on the states of ``key`` (one episode per seed, in order): ``key`` plus per-state ``states``
    (1 success, 0 failure), ``causes`` and ``lengths``, and the ``success`` rate."""
    from tqdm import tqdm

    from envs.demonstrator import DemoConfig, ScriptedDemonstrator, run_episode
    from gpayn_policies.provenance import software_versions

    env = pipeline_env(key)
    demo = ScriptedDemonstrator(DemoConfig(**key["demonstrator"]))
    states, causes, lengths = [], [], []
    bar = tqdm(state_seeds(key), desc=f"pipeline {key['object']} / {key['generator']}", unit="ep", disable=not progress,
               file=sys.stderr, dynamic_ncols=True)
    try:
        for seed in bar:
            steps, _ = run_episode(env, demo, seed=seed)
            info = steps[-1][5]
            states.append(int(bool(info["is_success"])))
            causes.append(str(info["cause"]))
            lengths.append(len(steps))
            bar.set_postfix(success=f"{sum(states)}/{len(states)}")
    finally:
        bar.close()
        env.close()
    return {**key, "software": software_versions(),  # this process's: a Dask worker may differ from the driver
            "states": states, "causes": causes, "lengths": lengths, "success": sum(states) / len(states)}


def ensure_pipeline(stored: dict | None, key: dict, progress: bool = True) -> tuple[dict, bool]:
    """``stored`` when it matches ``key``, else a fresh run; and whether it was computed now."""
    if is_cached(stored, key):
        assert stored is not None
        return stored, False
    return run_pipeline(key, progress), True


def _check_folder(folder: Path, obj: str, generator: str) -> Path:
    """The pair folder's ``results.json``; refuses a folder named after another configured pair."""
    from gpayn_policies.experiment import configured_pairs

    file = folder / "results.json"
    if not file.is_file():
        raise GpaynError(f"{file}: no such file (--out takes a pair folder written by experiment)")
    named = tuple(folder.resolve().name.split("__")[:2])
    if named in configured_pairs() and named != (obj, generator):
        raise GpaynError(f"{folder} holds {named[0]} / {named[1]}, not {obj} / {generator}")
    return file


@cli_main()
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gpayn_policies.pipeline_eval", description=__doc__.splitlines()[0])
    ap.add_argument("--object", required=True, help="object, e.g. 004_sugar_box")
    ap.add_argument("--generator", required=True, help="grasp generator: superquadric, vgn, true_pose")
    ap.add_argument("--episodes", type=int, default=20,
                    help="evaluation states, the runs' --eval-episodes (default 20, the cpu budget's)")
    ap.add_argument("--seed-base", type=int, default=None, help="first state's seed (default: the evaluation's)")
    ap.add_argument("--object-mass", type=float, default=None, help="mass [kg] of a mesh-file object")
    ap.add_argument("--out", type=Path, default=None,
                    help="pair folder holding results.json: store the outcomes there and rewrite its reports")
    ap.add_argument("--force", action="store_true", help="run again even if --out already holds a matching entry")
    a = ap.parse_args(argv)
    from gpayn_policies.results import describe_pipeline

    key = pipeline_key(a.object, a.generator, a.episodes, a.seed_base, a.object_mass)
    file = _check_folder(a.out, a.object, a.generator) if a.out is not None else None
    results = json.loads(file.read_text()) if file is not None else {}
    pipeline, fresh = ensure_pipeline(None if a.force else results.get("pipeline"), key)
    for i, (s, c, n) in enumerate(zip(pipeline["states"], pipeline["causes"], pipeline["lengths"], strict=True)):
        print(f"state {i:2d} (seed {pipeline['seed_base'] + i}): {'success' if s else 'failure'}, {c}, {n} steps")
    print(f"demo pipeline, {a.object} / {a.generator}: {describe_pipeline(pipeline)}" + ("" if fresh else " (stored)"))
    if file is not None:
        from gpayn_policies.experiment import rewrite_pair_report

        rewrite_pair_report(file.parent, pipeline)
        print(f"wrote {file} and the reports beside it")
    return 0


if __name__ == "__main__":
    sys.exit(main())
