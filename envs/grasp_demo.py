"""``python -m envs.grasp_demo``: one scripted reach-close-lift in the simulated world, saved as PNGs.

Builds the world, resets with the chosen grasp generator, runs the scripted demonstrator to the end of the episode
and writes the head-camera view and a side view at the pre-grasp pose, after closing, and at the end, plus a
strip of all three (``grasp_strip.png``). Exit code 0 on success, 1 if the grasp failed, 2 on bad input.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import numpy as np

from envs.errors import cli_main


def _save(path: Path, image: np.ndarray) -> None:
    from PIL import Image

    Image.fromarray(image).save(path)


@cli_main(usage=(ValueError,))
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m envs.grasp_demo", description=__doc__.splitlines()[0])
    ap.add_argument("--object", default="004_sugar_box",
                    help="object: a proxy (default 004_sugar_box), a real mesh (004_sugar_box_mesh, ...) or a mesh "
                         "file (OBJ/GLB/GLTF/STL/PLY, metres; needs --object-mass)")
    ap.add_argument("--object-mass", type=float, default=None, help="mass [kg] of a mesh-file --object")
    ap.add_argument("--generator", default="true_pose", help="grasp generator: true_pose (default), superquadric, vgn")
    ap.add_argument("--seed", type=int, default=0, help="episode seed (object pose)")
    ap.add_argument("--out", type=Path, default=Path("outputs/grasp_demo"),
                    help="folder for the PNG frames and summary")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    from envs import ICubGraspEnv
    from envs.demonstrator import ScriptedDemonstrator

    env = ICubGraspEnv(object=args.object, object_mass=args.object_mass, grasp_generator=args.generator,
                       render_mode="rgb_array")
    obs, info = env.reset(seed=args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    demo = ScriptedDemonstrator()
    demo.reset(env)
    frames: list[tuple[str, np.ndarray, np.ndarray]] = []

    def snap(label: str) -> None:
        frames.append((label, env.camera.rgb(env.data), env.render()))

    snap("pregrasp")
    terminated = truncated = False
    step_info: dict = {}
    total = 0.0
    while not (terminated or truncated):
        stage = demo.stage
        obs, reward, terminated, truncated, step_info = env.step(demo.act(obs))
        total += reward
        if stage == "close" and demo.stage == "lift":
            snap("closed")
    snap("end")
    for label, head, side in frames:
        _save(args.out / f"head_{label}.png", head)
        _save(args.out / f"side_{label}.png", side)
    strip = np.concatenate([np.concatenate([h, s], axis=0) for _, h, s in frames], axis=1)
    _save(args.out / "grasp_strip.png", strip)
    lift = step_info["object_z"] - info["object_init_pose"][2]
    print(f"{args.object} / {args.generator} seed {args.seed}: {step_info['cause']} after {env.steps} steps, "
          f"object lifted {100 * lift:.1f} cm, fingertips touching {int(obs['touch'].sum())}/5, return {total:.1f}")
    print(f"wrote {len(frames) * 2 + 1} PNGs to {args.out}/ (grasp_strip.png: head camera on top, side view below)")
    env.close()
    return 0 if step_info["is_success"] else 1


if __name__ == "__main__":
    sys.exit(main())
