"""Enrich throughput: rendering and CLIP frames/s measured apart (per worker count and CLIP batch size), against
rendering inside ``collect --images`` and encoding inside ``collect --clip``, end to end on the same episodes, and the
time estimate for the paper's 1M-frame vision dataset.

Steps, all on one state-only source collected first (``--episodes`` x ``--steps`` frames, ``true_pose``):
1. components, in this process: head-camera rendering by verified replay with 1 and N render workers
   (``gpayn_data.enrich_frames``); the same camera rendered inside ``collect``'s loop (``record_episode`` with
   images, timing ``env.camera.rgb``); CLIP on those images per batch size (batch 1 is what ``collect --clip``
   does every step); for reference, the head camera rendered at 299x224, the size CLIP resizes it to;
2. end to end, fresh CLI runs (one process each, like a user's): ``collect --images``, ``collect --clip``,
   ``enrich --images``, ``enrich --clip`` (the ``this run:`` rate each prints: replay/simulation, rendering, CLIP,
   writing and finalizing; not process start-up);
3. ratios (goals: adding CLIP by enrich >= 3x faster than collecting with ``--clip``; stored video no slower than in
   ``collect``) and the estimate of the time for 1M frames with CLIP here and on one GPU. No GPU figure is measured
   here: the GPU estimate combines the replay cost measured here with the assumed GPU rates printed with it.

    MUJOCO_GL=egl OMP_NUM_THREADS=1 .venv/bin/python benchmarks/enrich.py              # ~5 min on 2 idle cores
    .venv/bin/python benchmarks/enrich.py --episodes 4 --steps 60 --batch-sizes 1,8,32,64 --workers 1,2,4
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco
os.environ.setdefault("OMP_NUM_THREADS", "1")
if not os.environ.get("GPAYN_CLIP_WEIGHTS"):
    os.environ.setdefault("HF_HUB_OFFLINE", "1")  # CLIP's speed does not depend on its weights: no download

import numpy as np  # noqa: E402

RUN_LINE = re.compile(r"this run: (\d+) frames in ([\d.]+) s")
PAPER_FRAMES = 1_000_000


@dataclass
class Rate:
    frames: int
    seconds: float

    @property
    def fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else float("nan")


def cli(module: str, *args: str) -> Rate:
    """Run ``python -m module args`` and return the rate its ``this run:`` line reports."""
    proc = subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True, env=os.environ)
    match = RUN_LINE.search(proc.stdout)
    if proc.returncode != 0 or match is None:
        raise RuntimeError(f"{module} {' '.join(args)} exited {proc.returncode}\n{proc.stderr[-2000:]}")
    return Rate(int(match[1]), float(match[2]))


def time_rgb(env, spent: Rate) -> None:  # noqa: ANN001 - an ICubGraspEnv
    """Add the time of every ``env.camera.rgb`` call to ``spent``."""
    rgb = env.camera.rgb

    def timed(data, camera=None):  # noqa: ANN001, ANN202
        t0 = time.perf_counter()
        out = rgb(data, camera)
        spent.frames, spent.seconds = spent.frames + 1, spent.seconds + time.perf_counter() - t0
        return out

    env.camera.rgb = timed


def render_rates(source: Path, workers: list[int], scratch: Path) -> tuple[dict[int, Rate], Rate, np.ndarray]:
    """Head-camera frames by replay: wall-clock frames/s per worker count (from the first frame, so process start-up
    and scene building are left out), the render calls alone (1 worker) and the frames rendered."""
    from gpayn_data.enrich_frames import LocalRenderer, RenderPool
    from gpayn_data.metadata import episodes
    from gpayn_data.render import load_episode

    table = episodes(root=source)
    indices = range(len(table))
    local = LocalRenderer(source, table, lambda _: None)
    env = local.envs.get(load_episode(source, 0, table))  # the one scene of these episodes, built before timing
    env.camera.rgb(env.data)  # and its renderer
    calls, walls = Rate(0, 0.0), {}
    time_rgb(env, calls)
    t0 = time.perf_counter()
    images = np.concatenate([im for _, im in local.episodes(indices)])
    walls[1] = Rate(len(images), time.perf_counter() - t0)
    local.close()
    for n in (w for w in workers if w > 1):
        first: list[float] = []

        def started(_: int, first: list[float] = first) -> None:
            if not first:
                first.append(time.perf_counter())

        pool = RenderPool(source, n, scratch / f"frames_w{n}", started)
        try:
            frames = sum(len(im) for _, im in pool.episodes(indices))
        finally:
            pool.close()
        walls[n] = Rate(frames - 1, time.perf_counter() - first[0])
    for n, r in walls.items():
        print(f"  render by replay, {n} worker(s): {r.fps:.2f} frames/s", flush=True)
    return walls, calls, images


def replay_rates(source: Path) -> tuple[Rate, Rate]:
    """The replay alone (no rendering): resets (per episode) and steps (simulation, IK, state checks) apart."""
    from gpayn_data.enrich_frames import EnvCache
    from gpayn_data.metadata import episodes
    from gpayn_data.render import load_episode, replay

    table = episodes(root=source)
    envs, resets, steps = EnvCache(), Rate(0, 0.0), Rate(0, 0.0)
    for k in range(len(table)):
        ep = load_episode(source, k, table)
        env = envs.get(ep)
        marks: list[float] = []

        def mark(env, t: int, info: dict, marks: list[float] = marks) -> None:  # noqa: ANN001
            if t == 0:
                marks.append(time.perf_counter())

        t0 = time.perf_counter()
        replay(ep, mark, env=env)
        resets.frames, resets.seconds = resets.frames + 1, resets.seconds + marks[0] - t0
        steps.frames, steps.seconds = steps.frames + len(ep.actions), steps.seconds + time.perf_counter() - marks[0]
    envs.close()
    return resets, steps


def write_rates(source: Path, images: np.ndarray, scratch: Path) -> dict[str, Rate]:
    """Writing alone, through collect's crash-safe writer, as enrich's main process does: the source's frames plus
    CLIP features (random values) or plus the head video (PNG frames, AV1 encoding). Episodes are made paper-long
    (the source's frames repeated: 606 per CLIP episode, 60 per video episode here) so the per-episode costs (stats,
    spool, metadata) weigh per frame as they would on real demos."""
    from gpayn_data import features as F
    from gpayn_data.enrich import Source
    from gpayn_data.recorder import EpisodeRecord
    from gpayn_data.writer import EpisodeWriter

    src, rng, out = Source("bench/state", source), np.random.default_rng(0), {}
    frames0 = src.frames(0)
    for name, key, length, count in (("clip", F.CLIP, 606, 2), ("video", F.IMAGE, 60, 1)):
        added = {"images": key == F.IMAGE, "clip": key == F.CLIP}
        writer = EpisodeWriter(f"bench/write_{name}", scratch / f"write_{name}", src.output_features(added),
                               create=True)
        t0 = time.perf_counter()
        for _ in range(count):
            frames = [dict(frames0[t % len(frames0)]) for t in range(length)]
            for t, frame in enumerate(frames):
                frame[key] = images[t % len(images)] if key == F.IMAGE else rng.standard_normal(512).astype(np.float32)
            writer.add(EpisodeRecord(frames, src.row(0)))
        writer.close()
        out[name] = Rate(length * count, time.perf_counter() - t0)
        print(f"  write with {name} ({count} x {length} frames): {out[name].fps:.1f} frames/s", flush=True)
    return out


def render_in_collect(steps: int) -> Rate:
    """``env.camera.rgb`` as ``collect --images`` calls it: one recorded demo, timing only the render calls."""
    from envs.demonstrator import ScriptedDemonstrator
    from gpayn_data.recorder import make_env, record_episode

    env = make_env("004_sugar_box", "true_pose", images=True, clip=False, max_episode_steps=steps)
    spent = Rate(0, 0.0)
    time_rgb(env, spent)
    record_episode(env, ScriptedDemonstrator(), seed=0)
    env.close()
    return spent


def clip_rates(images: np.ndarray, batch_sizes: list[int]) -> tuple[dict[int, Rate], str]:
    from gpayn_data.enrich_frames import ClipBatcher

    out, batcher = {}, ClipBatcher(None, "cpu", 1)
    for b in batch_sizes:
        batcher.batch_size = b
        n = max(b, 32 // b * b)  # 32 frames (or one batch), the rendered ones repeated as needed
        frames = images[np.arange(n) % len(images)]
        batcher.encode(frames[:b])  # warm-up
        t0 = time.perf_counter()
        batcher.encode(frames)
        out[b] = Rate(n, time.perf_counter() - t0)
        print(f"  CLIP, batch {b}: {out[b].fps:.2f} frames/s", flush=True)
    return out, batcher.source


def small_render_rate(n: int = 8) -> tuple[Rate, Rate]:
    """Head camera at 640x480 vs at 299x224 (what CLIP resizes to), same scene and state."""
    import mujoco

    from envs import ICubGraspEnv

    env = ICubGraspEnv(object="004_sugar_box", grasp_generator="true_pose")
    env.reset(seed=0)
    small = mujoco.Renderer(env.model, height=224, width=299)
    rates = []
    for render in (lambda: env.camera.rgb(env.data),
                   lambda: (small.update_scene(env.data, camera=env.camera.camera), small.render())):
        render()
        t0 = time.perf_counter()
        for _ in range(n):
            render()
        rates.append(Rate(n, time.perf_counter() - t0))
    small.close()
    env.close()
    return rates[0], rates[1]


def end_to_end(src: Path, base: list[str], scratch: Path, batch: int, rounds: int) -> dict[str, Rate]:
    """collect vs enrich with --images and with --clip, as fresh CLI runs; the order alternates between rounds and
    the fastest of each is kept, so load from other jobs changing over time biases neither side."""
    pairs = {"--images": [], "--clip": ["--batch-size", str(batch)]}
    runs: dict[str, Rate] = {}
    for rnd in range(rounds):
        for flag, extra in pairs.items():
            order = ("collect", "enrich") if rnd % 2 == 0 else ("enrich", "collect")
            for tool in order:
                out = scratch / f"{tool}{flag}"
                if out.exists():
                    shutil.rmtree(out)
                if tool == "collect":
                    r = cli("gpayn_data.collect", "--repo", "bench/c", "--root", str(out), *base, flag)
                else:
                    r = cli("gpayn_data.enrich", "bench/state", "--root", str(src), flag, "--out-repo", "bench/e",
                            "--out-root", str(out), *extra)
                name = f"{tool} {flag}"
                print(f"  {name}: {r.frames} frames in {r.seconds:.1f} s", flush=True)
                if name not in runs or r.fps > runs[name].fps:
                    runs[name] = r
    return runs


def hours(fps: float, frames: int = PAPER_FRAMES) -> str:
    return f"{frames / fps / 3600:.1f} h" if fps > 0 else "n/a"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=2, help="episodes in the source dataset (default 2)")
    ap.add_argument("--steps", type=int, default=10, help="steps per episode (--max-episode-steps; default 10)")
    ap.add_argument("--workers", default="1,2", help="comma-separated render worker counts (default 1,2)")
    ap.add_argument("--batch-sizes", default="1,8,32", help="comma-separated CLIP batch sizes (default 1,8,32)")
    ap.add_argument("--rounds", type=int, default=2, help="rounds of the end-to-end CLI runs (default 2)")
    ap.add_argument("--gpu-render-ms", type=float, default=2.0,
                    help="ASSUMED head-camera render + read-back time on a GPU through EGL [ms] (default 2)")
    ap.add_argument("--gpu-clip-fps", type=float, default=2000.0,
                    help="ASSUMED CLIP ViT-B/32 images/s on one GPU at batch 256 (default 2000)")
    ap.add_argument("--gpu-cores", type=int, default=16, help="CPU cores of the GPU machine (default 16)")
    a = ap.parse_args()
    workers = sorted({1, *(int(w) for w in a.workers.split(",") if w)})
    batch_sizes = sorted({1, *(int(b) for b in a.batch_sizes.split(",") if b)})
    load = os.getloadavg()
    print(f"{os.cpu_count()} CPUs, load average {load[0]:.1f} at start (other jobs share these cores), "
          f"MUJOCO_GL={os.environ['MUJOCO_GL']}, {a.episodes} episodes x {a.steps} steps, no GPU used")
    with tempfile.TemporaryDirectory(prefix="gpayn_bench_enrich_") as tmp:
        scratch = Path(tmp)
        src = scratch / "state"
        base = ["--generator", "true_pose", "--episodes", str(a.episodes), "--max-episode-steps", str(a.steps)]
        state = cli("gpayn_data.collect", "--repo", "bench/state", "--root", str(src), *base)
        print(f"source: {state.frames} frames (collect state-only {state.fps:.1f} frames/s)", flush=True)
        print("components (this process):")
        walls, calls, images = render_rates(src, workers, scratch)
        in_collect = render_in_collect(min(a.steps, 24))
        print(f"  render calls: by replay {calls.fps:.2f}, inside collect's loop {in_collect.fps:.2f} frames/s",
              flush=True)
        full, small = small_render_rate()
        resets, steps = replay_rates(src)
        clips, clip_source = clip_rates(images, batch_sizes)
        writes = write_rates(src, images, scratch)
        print(f"end to end (CLI runs, {a.rounds} rounds alternating the order, best of each):")
        runs = end_to_end(src, base, scratch, max(batch_sizes), a.rounds)
    report(a, Measured(walls, calls, in_collect, full, small, resets, steps, clips, clip_source, writes, runs))


@dataclass
class Measured:
    walls: dict[int, Rate]
    calls: Rate
    in_collect: Rate
    full: Rate
    small: Rate
    resets: Rate
    steps: Rate
    clips: dict[int, Rate]
    clip_source: str
    writes: dict[str, Rate]
    runs: dict[str, Rate]


def report(a: argparse.Namespace, m: Measured) -> None:
    reset_ms = m.resets.seconds / m.resets.frames * 1e3
    print("\n== rendering: head camera 640x480 (frames/s) ==")
    for n, r in m.walls.items():
        print(f"enrich, replay + render, {n} worker(s): {r.fps:6.2f}")
    print(f"render calls alone: enrich {m.calls.fps:.2f}, inside collect --images' loop {m.in_collect.fps:.2f} (the "
          "same camera, renderer and pixels)")
    print(f"at 299x224, the size CLIP resizes to: {m.small.fps:.2f} vs {m.full.fps:.2f} at 640x480 "
          f"({1e3 / m.full.fps:.0f} -> {1e3 / m.small.fps:.0f} ms; not used: collect's features come from 640x480)")
    print(f"replay alone: reset {reset_ms:.0f} ms per episode, {m.steps.fps:.0f} steps/s (simulation, IK, state "
          "checks)")
    print(f"\n== CLIP ViT-B/32 on cpu ({m.clip_source} weights; the speed does not depend on them) ==")
    for b, r in m.clips.items():
        print(f"batch {b:3d}: {r.fps:6.2f} frames/s" + ("   (what collect --clip does: one image per step)"
                                                        if b == 1 else ""))
    print("\n== writing (collect's crash-safe writer, paper-long episodes) ==")
    print(f"with CLIP features: {m.writes['clip'].fps:.0f} frames/s; with head video (PNG + AV1): "
          f"{m.writes['video'].fps:.1f} frames/s")
    print("\n== end to end (frames/s; model loading, scene building, writing and finalizing included) ==")
    for name, r in m.runs.items():
        print(f"{name:<16} {r.fps:6.2f}")
    clip_x = m.runs["enrich --clip"].fps / m.runs["collect --clip"].fps
    video_x = m.runs["enrich --images"].fps / m.runs["collect --images"].fps
    print(f"adding CLIP: enrich --clip / collect --clip = {clip_x:.2f}x (goal >= 3x: "
          f"{'met' if clip_x >= 3 else 'NOT met'})")
    print(f"stored video: enrich --images / collect --images = {video_x:.2f}x (goal >= 1: "
          f"{'met' if video_x >= 1 else 'NOT met'})")
    best_b = max(m.clips, key=lambda b: m.clips[b].fps)
    render_ms, c1_ms, cb_ms = 1e3 / m.calls.fps, 1e3 / m.clips[1].fps, 1e3 / m.clips[best_b].fps
    print(f"why: per frame both pay the same render ({render_ms:.0f} ms, the exact pixels collect's CLIP saw); collect "
          f"adds CLIP at batch 1 ({c1_ms:.0f} ms), enrich at batch {best_b} ({cb_ms:.0f} ms): per frame the ratio is "
          f"{(render_ms + c1_ms) / (render_ms + cb_ms):.2f}x, and {(render_ms + c1_ms) / render_ms:.2f}x even if CLIP "
          "were free; >= 3x needs rendering far below CLIP's cost (a GPU). Short runs (the default) also carry fixed "
          "costs: model loading, scene building, per-episode reset and stats (--steps 200 for a closer look)")
    print(f"\n== estimate: the paper's {PAPER_FRAMES:,}-frame vision dataset (CLIP features) ==")
    print(f"this machine ({os.cpu_count()} cores, loaded as now): enrich --clip {hours(m.runs['enrich --clip'].fps)} "
          f"vs collect --clip {hours(m.runs['collect --clip'].fps)} (rates measured above)")
    replay_ms = 1e3 / m.steps.fps + reset_ms / 606  # a paper demo: ~606 frames (1M frames / 1650 demos)
    procs = max(1, a.gpu_cores - 1)
    render_fps = procs / ((replay_ms + a.gpu_render_ms) / 1e3)
    bound = {"render workers": render_fps, "CLIP": a.gpu_clip_fps, "writer": m.writes["clip"].fps}
    gpu_fps = min(bound.values())
    print(f"one GPU, ESTIMATE (no GPU here): {procs} render workers / (replay {replay_ms:.2f} ms per frame, measured "
          f"here, + GPU render {a.gpu_render_ms:g} ms ASSUMED) = {render_fps:.0f} frames/s; CLIP "
          f"{a.gpu_clip_fps:.0f} frames/s ASSUMED; writer {m.writes['clip'].fps:.0f} frames/s measured here -> "
          f"{gpu_fps:.0f} frames/s (bound: {min(bound, key=bound.__getitem__)}), {hours(gpu_fps)}; with video, the "
          f"writer's {m.writes['video'].fps:.1f} frames/s bounds it: {hours(m.writes['video'].fps)} "
          "(assumptions: --gpu-render-ms, --gpu-clip-fps, --gpu-cores)")


if __name__ == "__main__":
    main()
