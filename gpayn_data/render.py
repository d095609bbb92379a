"""``python -m gpayn_data.render REPO --episode K|--all``: MP4s of recorded episodes, made by exact replay.

A dataset stores each episode's seed and actions, and the simulation is deterministic, so an episode can be
re-simulated after the fact and rendered from any camera: reset with the episode's seed (``gpayn/seed`` in
``meta/episodes``), apply the stored actions and check, step by step, that the state equals the stored
``observation.state`` (a divergence stops with a message naming the step and the code versions involved). The
``close`` view is a free camera that follows the hand and the object; ``head`` is the robot's head camera; ``both``
puts them side by side. Every frame carries the step, the reward, the fingertip contacts and the object's height;
the last one the episode's outcome.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from envs.errors import GpaynError, cli_main
from envs.observation import RECORD_NAMES, record_index, record_vector

VIEWS = ("close", "head", "both")
WIDTH, HEIGHT = 480, 360


class ReplayDivergence(GpaynError):
    """Re-simulating an episode did not reproduce its stored states."""


@dataclass
class StoredEpisode:
    """What replay needs from one dataset episode."""

    index: int
    seed: int
    object: str
    generator: str
    states: np.ndarray
    """(T, D) records: stored ``observation.state`` + ``observation.environment_state`` (or an eval track's)."""
    actions: np.ndarray
    rewards: np.ndarray
    cause: str
    success: bool
    max_episode_steps: int
    recorded_with: str
    label: str = ""
    """Caption of the video (default "episode <index>")."""
    rotation: bool = True
    """Whether ``actions`` include the wrist rotation dims (the env's ``rotation`` option)."""
    object_source: str = ""
    """What the env is built from: ``object`` itself, or the mesh file a mesh-file object was imported from."""
    object_mass: float | None = None
    """The mass [kg] of a mesh-file object (None for named objects)."""
    state_names: tuple[str, ...] = RECORD_NAMES
    """What the columns of ``states`` are (an older dataset stores fewer elements; replay checks those it has)."""


def read_episode_frames(root: Path, index: int, columns: list[str] | None = None):  # noqa: ANN201 - pa.Table
    """The stored frames of episode ``index`` (a pyarrow table in frame order; all columns unless ``columns``).

    LeRobot saves every episode as its own row group(s), so only the row groups whose ``episode_index`` range holds
    ``index`` are read: replaying every episode of a 1M-frame dataset stays linear in its size (and no
    ``pyarrow.dataset`` start-up, ~1.5 s here, is paid)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    wanted = None if columns is None else list(dict.fromkeys([*columns, "episode_index", "frame_index"]))
    parts = []
    for path in sorted((Path(root) / "data").glob("chunk-*/file-*.parquet")):
        f = pq.ParquetFile(path)
        col = f.schema_arrow.get_field_index("episode_index")
        groups = [g for g in range(f.num_row_groups)
                  if (st := f.metadata.row_group(g).column(col).statistics) is None or not st.has_min_max
                  or st.min <= index <= st.max]
        if groups:
            table = f.read_row_groups(groups, columns=wanted)
            parts.append(table.filter(pa.array(table["episode_index"].to_numpy() == index)))
    if not parts:
        raise GpaynError(f"{root} stores no frames of episode {index}")
    return pa.concat_tables(parts).sort_by("frame_index")


def load_episode(root: Path, index: int, table=None) -> StoredEpisode:  # noqa: ANN001 - a pandas episode table
    """What replaying episode ``index`` of the dataset at ``root`` needs (``table``: its ``episodes()``, if read)."""
    from gpayn_data import features as F
    from gpayn_data.metadata import episodes, read_collection

    table = episodes(root=root) if table is None else table
    if not 0 <= index < len(table):
        raise GpaynError(f"{root} has episodes 0..{len(table) - 1}, not {index}")
    row = table.iloc[index]
    data = read_episode_frames(root, index, [F.STATE, F.ENV_STATE, F.ACTION, F.REWARD])
    feats = json.loads((Path(root) / "meta/info.json").read_text())["features"]
    names = tuple(feats[F.STATE].get("names") or ()) + tuple(feats[F.ENV_STATE].get("names") or ())
    collection = read_collection(root) or {}
    config = collection.get("config", {})
    runs = collection.get("runs", [])
    source, mass = object_source(config, str(row["object"]))
    return StoredEpisode(
        index=index, seed=int(row["seed"]), object=str(row["object"]), generator=str(row["grasp_generator"]),
        object_source=source, object_mass=mass,
        states=F.record(np.stack(data[F.STATE].to_numpy(zero_copy_only=False)),
                        np.stack(data[F.ENV_STATE].to_numpy(zero_copy_only=False))), state_names=names,
        actions=np.stack(data[F.ACTION].to_numpy(zero_copy_only=False)),
        rewards=data[F.REWARD].to_numpy(zero_copy_only=False).ravel(),
        cause=str(row["cause"]), success=bool(row["success"]),
        max_episode_steps=int(config.get("max_episode_steps", 2000)),
        recorded_with=", ".join(sorted({r.get("code_version", "?") for r in runs})) or "unknown")


def object_source(config: dict, name: str) -> tuple[str, float | None]:
    """How to rebuild the dataset object ``name``: a mesh-file object (``collect --object PATH``) by the file and the
    mass its collection config recorded, any other by its name."""
    from envs.mesh_import import mesh_object_name
    from gpayn_data.collect_config import split_object_ref

    for entry in config.get("objects", []):
        path, mass = split_object_ref(entry)
        if mass is not None and mesh_object_name(path) == name:
            if not Path(path).is_file():
                raise GpaynError(f"episode object {name} was imported from {path}, which no longer exists; put "
                                 "the mesh back there to replay it")
            return path, mass
    return name, None


Hook = Callable[[object, int, dict], None]


def replay_env(ep: StoredEpisode):  # noqa: ANN201 - an ICubGraspEnv
    """A state-only env that can replay ``ep`` (and any episode with the same object, generator, cap, rotation)."""
    from envs import ICubGraspEnv

    return ICubGraspEnv(object=ep.object_source or ep.object, object_mass=ep.object_mass, obs_mode="state",
                        grasp_generator=ep.generator, max_episode_steps=ep.max_episode_steps, rotation=ep.rotation)


def replay(ep: StoredEpisode, on_frame: Hook | None = None, env=None) -> dict:  # noqa: ANN001
    """Re-simulate ``ep``, calling ``on_frame(env, t, info)`` before each step and once after the last (``info``
    holds the env's full observation record there, ``"record"``); returns the final step's info. Raises
    ``ReplayDivergence`` at the first state that differs from the stored one.

    ``env`` (from ``replay_env``) is reused and left open, so a caller replaying many episodes builds each scene
    once; without it a fresh env is made and closed."""
    from gpayn_data.metadata import code_version

    own = env is None
    env = replay_env(ep) if own else env
    try:
        idx = record_index(tuple(ep.state_names))
        obs, info = env.reset(seed=ep.seed)
        for t, action in enumerate(ep.actions):
            full = record_vector(obs)
            state = full[idx]  # the elements ``states`` holds
            if not np.array_equal(state, ep.states[t]):
                import mujoco

                diff = float(np.abs(state - ep.states[t]).max())
                raise ReplayDivergence(
                    f"episode {ep.index} diverges from its stored states at step {t} (max |difference| {diff:.3g}): "
                    f"recorded with gpayn {ep.recorded_with}, replayed with gpayn {code_version()} and mujoco "
                    f"{mujoco.__version__}")
            if on_frame is not None:
                on_frame(env, t, {**info, "reward": float(ep.rewards[t - 1]) if t else 0.0, "record": full})
            obs, _, _, _, info = env.step(action)
        if on_frame is not None:
            on_frame(env, len(ep.actions), {**info, "reward": float(ep.rewards[-1]), "final": True,
                                            "record": record_vector(obs)})
        return info
    finally:
        if own:
            env.close()


class Framer:
    """Renders the requested view of an env state and writes the annotation onto it."""

    def __init__(self, view: str, ep: StoredEpisode) -> None:
        self.view, self.ep = view, ep
        self._renderer = None

    def _close_view(self, env) -> np.ndarray:  # noqa: ANN001 - an ICubGraspEnv
        import mujoco

        from envs.perception.camera import ensure_offscreen_gl

        if self._renderer is None:
            ensure_offscreen_gl()
            self._renderer = mujoco.Renderer(env.model, height=HEIGHT, width=WIDTH)
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        hand, _ = env.eef_pose()
        cam.lookat[:] = 0.5 * (hand + env.object_pos)
        cam.distance, cam.azimuth, cam.elevation = 0.55, 120.0, -20.0
        self._renderer.update_scene(env.data, camera=cam)
        return self._renderer.render().copy()

    def _head_view(self, env) -> np.ndarray:  # noqa: ANN001
        from PIL import Image

        rgb = env.camera.rgb(env.data)
        return np.asarray(Image.fromarray(rgb).resize((WIDTH, HEIGHT)))

    def frame(self, env, t: int, info: dict) -> np.ndarray:  # noqa: ANN001
        views = {"close": [self._close_view], "head": [self._head_view],
                 "both": [self._close_view, self._head_view]}[self.view]
        image = np.concatenate([v(env) for v in views], axis=1)
        return self._annotate(image, env, t, info)

    def _annotate(self, image: np.ndarray, env, t: int, info: dict) -> np.ndarray:  # noqa: ANN001
        from PIL import Image, ImageDraw

        n = int(np.asarray(env.touch()).sum())
        z = float(env.object_pos[2])
        lines = [f"{self.ep.label or f'episode {self.ep.index}'}  {self.ep.object} / {self.ep.generator}  "
                 f"seed {self.ep.seed}",
                 f"step {t}/{len(self.ep.actions)}  reward {info.get('reward', 0.0):+.2f}  contacts {n}/5  "
                 f"object z {z:.3f} m"]
        if info.get("final"):
            lines.append(f"outcome: {'SUCCESS' if self.ep.success else 'failure'} ({self.ep.cause})")
        img = Image.fromarray(image)
        draw = ImageDraw.Draw(img)
        draw.rectangle([0, 0, img.width, 14 * len(lines) + 6], fill=(0, 0, 0))
        for i, line in enumerate(lines):
            draw.text((6, 3 + 14 * i), line, fill=(255, 255, 255))
        return np.asarray(img)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()


def render_episode(root: Path, index: int, out: Path, view: str = "close", stride: int = 1, fps: int = 40) -> Path:
    """Write ``out`` (MP4, H.264) of dataset episode ``index``: every ``stride``-th step and the last, annotated."""
    return write_video(load_episode(root, index), out, view, stride, fps)


def write_video(ep: StoredEpisode, out: Path, view: str = "close", stride: int = 1, fps: int = 40) -> Path:
    """Replay ``ep`` (from a dataset or recorded during an evaluation) into the MP4 ``out``."""
    import av

    framer = Framer(view, ep)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp.mp4")
    container = av.open(str(tmp), mode="w")
    stream = None
    try:
        def write(env, t: int, info: dict) -> None:  # noqa: ANN001
            nonlocal stream
            if t % stride and not info.get("final"):
                return
            image = framer.frame(env, t, info)
            if stream is None:
                stream = container.add_stream("libx264", rate=max(1, round(fps / stride)))
                stream.width, stream.height, stream.pix_fmt = image.shape[1], image.shape[0], "yuv420p"
            for packet in stream.encode(av.VideoFrame.from_ndarray(image, format="rgb24")):
                container.mux(packet)

        replay(ep, write)
        for packet in stream.encode():
            container.mux(packet)
    finally:
        container.close()
        framer.close()
    tmp.replace(out)
    return out


def _episodes(a: argparse.Namespace, n: int) -> Iterator[int]:
    return iter(range(n)) if a.all else iter([a.episode])


@cli_main(failures=(ReplayDivergence,))
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gpayn_data.render", description=__doc__.splitlines()[0])
    ap.add_argument("repo", help="dataset repo id, e.g. local/icub_sugar")
    ap.add_argument("--root", type=Path, default=None, help="dataset directory (default datasets/<repo>)")
    which = ap.add_mutually_exclusive_group(required=True)
    which.add_argument("--episode", type=int, help="episode index to render")
    which.add_argument("--all", action="store_true", help="render every episode")
    ap.add_argument("--camera", choices=VIEWS, default="close",
                    help="close (a camera following the hand and the object; default), head, or both side by side")
    ap.add_argument("--stride", type=int, default=2,
                    help="render every N-th step (default 2: a 20 fps video of the 40 Hz control; 1: every step)")
    ap.add_argument("--out", type=Path, default=None, help="output folder (default outputs/<repo>/videos)")
    a = ap.parse_args(argv)
    from gpayn_data.metadata import default_root, episodes

    root = a.root or default_root(a.repo)
    out = a.out or Path("outputs") / a.repo / "videos"
    if not (root / "meta/info.json").is_file():
        raise GpaynError(f"no dataset at {root}")
    if a.stride < 1:
        raise GpaynError(f"--stride must be >= 1, got {a.stride}")
    from gpayn_data.integrity import require_intact

    require_intact(root)
    n = len(episodes(root=root))
    for k in _episodes(a, n):
        path = render_episode(root, k, out / f"episode_{k:06d}_{a.camera}.mp4", a.camera, a.stride)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
