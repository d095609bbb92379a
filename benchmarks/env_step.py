"""Env step throughput on training-like actions (state and vision modes), the IK's share, and the overhead of a state
step over its raw physics.

The actions imitate an early G-PAYN / SAC run rather than small random ones (which never load the IK): per episode
(seeded), the scripted demonstrator's action is the policy mean; a slowly varying bias on the 6 Cartesian dims (the
policy's mean drifting off the demonstration) plus occasional saturated pushes in one direction drive the accumulated
Cartesian target against the reach and joint limits, as a policy does when it pushes until the IK fails; SAC's
exploration at high entropy is added as Gaussian noise (std 0.3..1 per episode) before the tanh squashing. The
Cartesian part depends only on the episode seed, the step and the grasp proposal, so an IK change is measured on the
same target sequence (the finger part follows the demonstrator's closed loop).

The ratio compares a `state` env step (action scaling, IK, finger targets, 5 physics steps, contacts, reward,
observation) with 5 `mj_step` calls replayed from the very same simulator states, so both see the same contacts.
``--actions random`` gives the old small uniform actions (+-0.3) for comparison.
Run: python benchmarks/env_step.py [--steps N] [--vision-steps N] [--object NAME] [--actions training|random]
"""

from __future__ import annotations

import argparse
import time
from collections import Counter
from dataclasses import dataclass, field

import mujoco
import numpy as np

from envs import ICubGraspEnv
from envs.demonstrator import ScriptedDemonstrator


@dataclass
class TrainingLikeActions:
    """Demonstrator mean + drifting Cartesian bias + saturated pushes + tanh-squashed Gaussian exploration."""

    horizon: int = 2000
    """Longest episode the per-episode noise is drawn for [steps]."""
    sigma: tuple[float, float] = (0.3, 1.0)
    """Range of the per-episode exploration std (pre-tanh), drawn log-uniformly."""
    bias_std: float = 0.6
    """Stationary std of the Cartesian mean bias (pre-tanh); an Ornstein-Uhlenbeck process."""
    bias_tau: float = 50.0
    """Correlation time of that bias [steps]."""
    push_every: float = 150.0
    """Mean steps between pushes (a Poisson process)."""
    push_length: tuple[int, int] = (20, 120)
    """Push duration range [steps]."""
    push_strength: float = 3.0
    """Pre-tanh mean added along the push direction (3 = tanh 0.995: full speed)."""
    demo: ScriptedDemonstrator = field(default_factory=ScriptedDemonstrator)

    def reset(self, env: ICubGraspEnv, seed: int) -> None:
        rng = np.random.default_rng(seed)
        self.demo.reset(env)
        n, self.t = self.horizon, 0
        self.std = float(np.exp(rng.uniform(*np.log(self.sigma))))
        self.eps = rng.standard_normal((n, 15))
        a = np.exp(-1.0 / self.bias_tau)
        kicks = rng.standard_normal((n, 6)) * self.bias_std * np.sqrt(1 - a * a)
        bias = np.zeros((n, 15))
        b = rng.standard_normal(6) * self.bias_std
        for t in range(n):
            b = a * b + kicks[t]
            bias[t, :6] = b
        t = int(rng.exponential(self.push_every))
        while t < n:
            length = int(rng.integers(*self.push_length))
            d = np.zeros(6)
            dims = slice(0, 3) if rng.random() < 0.7 else slice(3, 6)  # mostly position, sometimes orientation
            v = rng.standard_normal(3)
            d[dims] = v / np.linalg.norm(v)
            bias[t:t + length, :6] += self.push_strength * d
            t += length + int(rng.exponential(self.push_every))
        self.bias = bias

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        mean = np.arctanh(np.clip(self.demo.act(obs).astype(np.float64), -0.995, 0.995))
        t = min(self.t, self.horizon - 1)
        self.t += 1
        return np.tanh(mean + self.bias[t] + self.std * self.eps[t]).astype(np.float32)


class RandomActions:
    """Small uniform actions (the benchmark's old driver): the IK hardly ever leaves its damped-least-squares path."""

    def reset(self, env: ICubGraspEnv, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        return self.rng.uniform(-0.3, 0.3, 15).astype(np.float32)


@dataclass
class Rollout:
    steps: int = 0
    env_s: float = 0.0
    ik_s: float = 0.0
    ik_solves: int = 0
    fallbacks: int = 0
    qp_iterations: int = 0
    ik_failures: int = 0
    episodes: int = 0
    causes: Counter = field(default_factory=Counter)
    states: list = field(default_factory=list)

    def line(self) -> str:
        n = max(self.steps, 1)
        fb = self.fallbacks / max(self.ik_solves, 1)
        return (f"{n / self.env_s:8.1f} env steps/s ({1e3 * self.env_s / n:.3f} ms/step; IK {1e3 * self.ik_s / n:.3f} "
                f"ms/step, fallback {100 * fb:.1f} % of solves, {self.qp_iterations / n:.2f} QP it/step, "
                f"IK failures {1e3 * self.ik_failures / n:.1f}/1000 steps)")


def rollout(env: ICubGraspEnv, driver, steps: int, seed0: int = 0, record: bool = False) -> Rollout:
    """``steps`` env steps over episodes seeded seed0, seed0+1, ...; episode ends as the env says (all counted)."""
    out = Rollout()
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    size = mujoco.mj_stateSize(env.model, spec)
    seed = seed0
    while out.steps < steps:
        obs, _ = env.reset(seed=seed)
        driver.reset(env, seed)
        seed += 1
        env.ik.reset_stats()  # count the steps only, not the reset's hidden approach
        done = False
        while not done and out.steps < steps:
            action = driver.act(obs)
            t = time.perf_counter()
            obs, _, term, trunc, info = env.step(action)
            out.env_s += time.perf_counter() - t
            out.steps += 1
            if record:
                buf = np.empty(size)
                mujoco.mj_getState(env.model, env.data, buf, spec)  # with the ctrl this step applied
                out.states.append(buf)
            done = term or trunc
        if done:
            out.episodes += 1
            out.causes[info["cause"]] += 1
        st = env.ik.stats
        out.ik_s += st.seconds
        out.ik_solves += st.solves
        out.fallbacks += st.fallbacks
        out.qp_iterations += st.qp_iterations
        out.ik_failures += st.failures
    return out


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
    ap.add_argument("--actions", choices=("training", "random"), default="training")
    ap.add_argument("--seed", type=int, default=0, help="first episode seed")
    args = ap.parse_args()

    def driver():  # noqa: ANN202
        return TrainingLikeActions() if args.actions == "training" else RandomActions()

    env = ICubGraspEnv(object=args.object)
    r = rollout(env, driver(), args.steps, args.seed, record=True)
    t_raw = raw_physics(env, r.states)
    print(f"{args.actions} actions, {args.object}: {r.steps} steps, {r.episodes} finished episodes, causes "
          + " ".join(f"{k}:{v}" for k, v in sorted(r.causes.items())))
    print(f"state  mode: {r.line()}")
    print(f"raw physics: {r.steps / t_raw:8.1f} (5 x mj_step)/s ({1e3 * t_raw / r.steps:.3f} ms)")

    if args.vision_steps > 0:
        venv = ICubGraspEnv(object=args.object, obs_mode="vision")
        rollout(venv, driver(), 5, args.seed)  # warm up renderer and CLIP
        v = rollout(venv, driver(), args.vision_steps, args.seed)
        print(f"vision mode: {v.steps / v.env_s:8.1f} env steps/s  ({1e3 * v.env_s / v.steps:.1f} ms/step, "
              f"CLIP weights: {venv.clip.source}, device {venv.clip.device})")
    print(f"ratio state-step / raw-physics = {r.env_s / t_raw:.2f}x (target <= 1.5x)")


if __name__ == "__main__":
    main()
