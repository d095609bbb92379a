"""Superquadric fit time per call, numeric (finite-difference) vs analytic Jacobian, and where an env reset spends
its time with the ``superquadric`` generator.

The fits run on the clouds the generator fitted during real env resets (head-camera depth + segmentation) of a few
objects and seeds. Three fits are timed on the same clouds, interleaved, best of ``--repeats``:

- ``baseline``: the fit as committed at ``--baseline-rev`` (the numeric-Jacobian code before this speed-up), loaded
  from git; skipped if git or that revision is not available;
- ``2-point``: today's residuals with SciPy's finite-difference Jacobian (``fit_superquadric(jac="2-point")``);
- ``analytic``: today's fit.

Times are CPU time of this process (``time.process_time``), which a busy shared machine disturbs less than wall time;
``--wall`` uses wall time. ``ratio`` is old / new; ``max param diff`` the largest difference of the fitted centre,
rotation matrix, semi-axes or exponents over all clouds.

The reset breakdown wraps, without editing the env, the pieces of ``ICubGraspEnv._try_reset``: depth +
segmentation render (one pass, ``HeadCamera.depth_and_geom_mask``), point cloud, fit, candidate search (the IK
reachability checks of ``first_reachable``), the reset IK (``solve_reset`` to the 10 cm pre-grasp: the result of the
chosen candidate's check, see ``GraspScene.reset_ik``), the 50-step minimum-jerk move and the 50-step approach (each
step an IK solve and 5 physics steps); "other" is what is left (state reset, settling, bookkeeping).

    MUJOCO_GL=egl OMP_NUM_THREADS=1 .venv/bin/python benchmarks/superquadric_fit.py
    MUJOCO_GL=egl .venv/bin/python benchmarks/superquadric_fit.py --objects 004_sugar_box --seeds 0,1,2 --resets 20
"""

from __future__ import annotations

import argparse
import copy
import importlib.util
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

import envs.episode_start as env_module  # the reset sequence's mujoco (min-jerk steps timed)
from envs import ICubGraspEnv
from envs.grasping import superquadric as sq
from envs.grasping.base import GraspScene
from envs.grasping.superquadric_shape import Superquadric

ROOT = Path(__file__).resolve().parents[1]
OBJECTS = "004_sugar_box,006_mustard_bottle,010_potted_meat_can,021_bleach_cleanser"


class _CloudRecorder(sq.SuperquadricGenerator):
    """The superquadric generator, keeping each cloud it fits and the random stream it fits it with."""

    def __init__(self) -> None:
        super().__init__()
        self.clouds: list[tuple[np.ndarray, np.random.Generator]] = []

    def propose(self, scene: GraspScene):  # noqa: ANN201
        cloud = sq.scene_cloud(scene, self.name)
        self.clouds.append((cloud, copy.deepcopy(scene.rng)))
        return super().propose(scene)


def env_clouds(objects: list[str], seeds: list[int]) -> list[tuple[str, np.ndarray, np.random.Generator]]:
    out = []
    for obj in objects:
        env = ICubGraspEnv(object=obj, grasp_generator="superquadric")
        env.generator = recorder = _CloudRecorder()
        for seed in seeds:
            env.reset(seed=seed)
        env.close()
        out += [(obj, cloud, rng) for cloud, rng in recorder.clouds]
    return out


def baseline_fit(rev: str) -> Callable | None:
    """``fit_superquadric`` as committed at ``rev``, or None when git cannot show it."""
    try:
        source = subprocess.run(["git", "show", f"{rev}:envs/grasping/superquadric.py"], cwd=ROOT, check=True,
                                capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        print(f"baseline {rev}: not available ({exc}); timing only 2-point vs analytic")
        return None
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "superquadric_baseline.py"
        path.write_text(source)
        spec = importlib.util.spec_from_file_location("superquadric_baseline", path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module  # dataclasses look their module up
        spec.loader.exec_module(module)
    return module.fit_superquadric


PARAMS = ("center", "axes", "eps", "rotation")


def param_diffs(fits_a: list[Superquadric], fits_b: list[Superquadric]) -> dict[str, float]:
    """Largest absolute difference of each parameter over all pairs of fits."""
    return {k: max(float(np.abs(getattr(a, k) - getattr(b, k)).max()) for a, b in zip(fits_a, fits_b, strict=True))
            for k in PARAMS}


def time_fits(fits: dict[str, Callable], clouds: list, repeats: int, clock: Callable[[], float]) -> tuple[dict, dict]:
    """Best-of-``repeats`` mean time per fit [s] of each fit on all clouds (interleaved), and the fits themselves."""
    best = {name: np.inf for name in fits}
    results: dict[str, list] = {}
    for _ in range(repeats):
        for name, fit in fits.items():
            t0 = clock()
            results[name] = [fit(cloud, rng=copy.deepcopy(rng)) for _, cloud, rng in clouds]
            best[name] = min(best[name], (clock() - t0) / len(clouds))
    return best, results


class _StepProxy:
    """The env module's ``mujoco``, with ``mj_step`` timed into the current phase."""

    def __init__(self, breakdown: ResetBreakdown) -> None:
        self._breakdown = breakdown

    def __getattr__(self, name: str):  # noqa: ANN204
        return getattr(mujoco, name)

    def mj_step(self, *args, **kwargs) -> None:  # noqa: ANN002, ANN003
        t0 = time.perf_counter()
        mujoco.mj_step(*args, **kwargs)
        if self._breakdown.phase == "minjerk":
            self._breakdown.add("min-jerk move (50 steps)", time.perf_counter() - t0)


class ResetBreakdown:
    """Wall time of the pieces of ``_try_reset`` over some resets of one env (see the module docstring)."""

    def __init__(self, env: ICubGraspEnv) -> None:
        self.env, self.phase = env, "other"
        self.totals: dict[str, float] = defaultdict(float)
        self.attempts = 0
        gen, ik = env.generator, env.ik
        try_reset = env._try_reset

        def counted_try_reset() -> bool:
            self.attempts += 1
            self.phase = "other"
            return try_reset()

        env._try_reset = counted_try_reset
        self._wrap_attr(env, "_render_depth", "depth + segmentation render")
        self._wrap_module(sq, "object_point_cloud", "point cloud")
        self._wrap_module(sq, "fit_superquadric", "superquadric fit")
        self._wrap_module(sq, "grasp_candidates", "candidate search (IK checks)")  # the analytic candidates
        first_reachable = sq.first_reachable

        def timed_first_reachable(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
            self.phase = "candidates"
            try:
                return self._timed("candidate search (IK checks)", first_reachable, *args, **kwargs)
            finally:
                self.phase = "other"

        sq.first_reachable = timed_first_reachable
        propose = gen.propose

        def timed_propose(scene):  # noqa: ANN001, ANN202
            out = propose(scene)
            self.phase = "ik"
            return out

        gen.propose = timed_propose
        solve_reset = ik.solve_reset

        def timed_solve_reset(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
            if self.phase != "ik":
                return solve_reset(*args, **kwargs)
            out = self._timed("reset IK (solve_reset)", solve_reset, *args, **kwargs)
            self.phase = "minjerk"
            return out

        ik.solve_reset = timed_solve_reset
        reset_ik = self._saved_reset_ik = GraspScene.reset_ik

        def timed_reset_ik(scene, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
            if self.phase != "ik":  # a reachability check
                return reset_ik(scene, *args, **kwargs)
            self.phase = "reset IK"  # the env's own, reused from the checks (or solved: not timed twice)
            out = self._timed("reset IK (solve_reset)", reset_ik, scene, *args, **kwargs)
            self.phase = "minjerk"
            return out

        GraspScene.reset_ik = timed_reset_ik
        apply = env._apply

        def timed_apply(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
            self.phase = "approach"
            return self._timed("approach (50 steps)", apply, *args, **kwargs)

        env._apply = timed_apply
        update_contacts = env._update_contacts
        env._update_contacts = lambda: self._timed("approach (50 steps)", update_contacts)
        env_module.mujoco = _StepProxy(self)

    def add(self, name: str, seconds: float) -> None:
        self.totals[name] += seconds

    def _timed(self, name: str, fn: Callable, *args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            self.add(name, time.perf_counter() - t0)

    def _wrap_attr(self, obj: object, attr: str, name: str) -> None:
        fn = getattr(obj, attr)
        setattr(obj, attr, lambda *a, **k: self._timed(name, fn, *a, **k))

    def _wrap_module(self, module: object, attr: str, name: str) -> None:
        fn = getattr(module, attr)
        setattr(module, attr, lambda *a, **k: self._timed(name, fn, *a, **k))

    def run(self, seeds: list[int]) -> float:
        """Mean wall time per reset [s]."""
        t0 = time.perf_counter()
        for seed in seeds:
            self.env.reset(seed=seed)
        return (time.perf_counter() - t0) / len(seeds)


def reset_breakdown(obj: str, resets: int, jac: str) -> None:
    saved = {name: getattr(sq, name) for name in ("object_point_cloud", "fit_superquadric", "grasp_candidates",
                                                   "first_reachable")}
    env = ICubGraspEnv(object=obj, grasp_generator="superquadric")
    env.generator = sq.SuperquadricGenerator(jac=jac)
    env.reset(seed=10_000)  # warm up the renderer
    breakdown = ResetBreakdown(env)
    try:
        per_reset = breakdown.run(list(range(resets)))
    finally:
        env_module.mujoco = mujoco
        GraspScene.reset_ik = breakdown._saved_reset_ik
        for name, fn in saved.items():
            setattr(sq, name, fn)
        env.close()
    print(f"\nreset breakdown, superquadric generator ({jac} Jacobian), {obj}: {resets} resets, "
          f"{breakdown.attempts} attempts (object poses tried), wall time")
    print(f"  {'piece':40s} {'ms/reset':>9s} {'ms/attempt':>11s} {'share':>6s}")
    parts = dict(breakdown.totals)
    parts["other (state reset, settling, ...)"] = per_reset * resets - sum(parts.values())
    for name, total in parts.items():
        print(f"  {name:40s} {1e3 * total / resets:9.1f} {1e3 * total / breakdown.attempts:11.1f} "
              f"{total / (per_reset * resets):6.1%}")
    print(f"  {'total':40s} {1e3 * per_reset:9.1f} {1e3 * per_reset * resets / breakdown.attempts:11.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", default=OBJECTS, help="comma-separated objects whose reset clouds are fitted")
    ap.add_argument("--seeds", default="0,1", help="comma-separated reset seeds per object")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--baseline-rev", default="796fadf", help="git revision of the numeric-Jacobian fit to compare")
    ap.add_argument("--wall", action="store_true", help="time the fits in wall time instead of CPU time")
    ap.add_argument("--reset-object", default="004_sugar_box")
    ap.add_argument("--resets", type=int, default=10)
    ap.add_argument("--reset-jac", default="analytic,2-point", help="fit Jacobians of the reset breakdowns")
    args = ap.parse_args()

    clouds = env_clouds(args.objects.split(","), [int(s) for s in args.seeds.split(",")])
    fits: dict[str, Callable] = {}
    old = baseline_fit(args.baseline_rev)
    if old is not None:
        fits[f"baseline {args.baseline_rev}"] = old
    fits["2-point"] = lambda cloud, rng: sq.fit_superquadric(cloud, rng=rng, jac="2-point")
    fits["analytic"] = sq.fit_superquadric
    clock = time.perf_counter if args.wall else time.process_time
    best, results = time_fits(fits, clouds, args.repeats, clock)
    sizes = [len(cloud) for _, cloud, _ in clouds]
    print(f"{len(clouds)} clouds from env resets ({args.objects}; seeds {args.seeds}), {min(sizes)}-{max(sizes)} "
          f"points; {'wall' if args.wall else 'CPU'} time per fit, best of {args.repeats}:")
    new = best["analytic"]
    for name, seconds in best.items():
        line = f"  {name:16s} {1e3 * seconds:7.1f} ms/fit"
        if name != "analytic":
            diffs = param_diffs(results[name], results["analytic"])
            line += (f"   ratio {seconds / new:.2f}   max param diff {max(diffs.values()):.1e} ("
                     + ", ".join(f"{k} {v:.1e}" for k, v in diffs.items()) + ")")
        print(line)
    for jac in args.reset_jac.split(","):
        reset_breakdown(args.reset_object, args.resets, jac)


if __name__ == "__main__":
    main()
