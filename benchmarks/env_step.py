"""Env step throughput (state and vision modes) and the overhead of a state step over its raw physics.

The ratio compares a `state` env step (action scaling, IK, finger targets, 5 physics steps, contacts, reward,
observation) with 5 `mj_step` calls replayed from the very same simulator states, so both see the same contacts.
Run: MUJOCO_GL=egl python benchmarks/env_step.py [--steps N] [--vision-steps N] [--object NAME]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from envs import ICubGraspEnv


def rollout(env: ICubGraspEnv, steps: int, rng: np.random.Generator, record: bool = False):
    env.reset(seed=0)
    states, elapsed = [], 0.0
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    size = mujoco.mj_stateSize(env.model, spec)
    for _ in range(steps):
        action = rng.uniform(-0.3, 0.3, 15).astype(np.float32)
        if record:
            buf = np.empty(size)
            mujoco.mj_getState(env.model, env.data, buf, spec)
        t = time.perf_counter()
        _, _, term, trunc, _ = env.step(action)
        elapsed += time.perf_counter() - t
        if record:
            mujoco.mj_getState(env.model, env.data, buf, spec)  # ctrl as applied for this step
            states.append(buf)
        if term or trunc:
            env.reset()
    return elapsed, states


def raw_physics(env: ICubGraspEnv, states: list[np.ndarray]) -> float:
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    data = mujoco.MjData(env.model)
    elapsed = 0.0
    for s in states:
        mujoco.mj_setState(env.model, data, s, spec)
        t = time.perf_counter()
        mujoco.mj_step(env.model, data, nstep=5)
        elapsed += time.perf_counter() - t
    return elapsed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--vision-steps", type=int, default=60)
    ap.add_argument("--object", default="004_sugar_box")
    args = ap.parse_args()
    rng = np.random.default_rng(0)

    env = ICubGraspEnv(object=args.object)
    t_env, states = rollout(env, args.steps, rng, record=True)
    t_raw = raw_physics(env, states)
    print(f"state  mode: {args.steps / t_env:8.1f} env steps/s  ({1e3 * t_env / args.steps:.3f} ms/step)")
    print(f"raw physics: {args.steps / t_raw:8.1f} (5 x mj_step)/s ({1e3 * t_raw / args.steps:.3f} ms)")

    venv = ICubGraspEnv(object=args.object, obs_mode="vision")
    rollout(venv, 5, rng)  # warm up renderer and CLIP
    t_vis, _ = rollout(venv, args.vision_steps, rng)
    print(f"vision mode: {args.vision_steps / t_vis:8.1f} env steps/s  ({1e3 * t_vis / args.vision_steps:.1f} ms/step, "
          f"CLIP weights: {venv.clip.source}, device {venv.clip.device})")
    print(f"ratio state-step / raw-physics = {t_env / t_raw:.2f}x (target <= 1.5x)")


if __name__ == "__main__":
    main()
