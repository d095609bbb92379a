"""Warm-start transitions straight from a gpayn LeRobot dataset's parquet files, column-wise.

LeRobot's ``ReplayBuffer.from_lerobot_dataset`` builds transitions one ``dataset[i]`` at a time in Python (and
loses the truncated flag); here the needed columns are read with pyarrow in one pass, stacked with numpy and copied
once into the preallocated tensors of our ``ReplayBuffer`` on the training device (``benchmarks/buffer_load.py``
compares both). The dataset's features and action scaling are checked against the env contract first.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import torch

from envs import constants as C
from envs.observation import ObsMode, observation_spec
from envs.perception.flare import flare_from_episode_embeddings
from envs.reward import UNLEARNABLE_CAUSES
from gpayn_data import features as F
from gpayn_data.integrity import require_intact
from gpayn_data.metadata import DatasetError, default_root, episodes, require_current_format
from gpayn_policies.buffer import Batch, ReplayBuffer
from gpayn_policies.errors import ReplayBufferError

log = logging.getLogger(__name__)


def check_dataset(root: Path, mode: ObsMode) -> dict:
    """Raise ``ReplayBufferError`` listing every mismatch between the dataset and what training expects."""
    info_path = Path(root) / "meta/info.json"
    if not info_path.is_file():
        raise ReplayBufferError(f"no LeRobot dataset at {root} (meta/info.json missing)")
    try:
        require_intact(root)  # every file opens and the counts agree, before anything reads the frames
        require_current_format(root)
    except DatasetError as e:
        raise ReplayBufferError(str(e)) from None
    info = json.loads(info_path.read_text())
    feats = info["features"]
    problems = []
    if info.get("codebase_version", "").split(".")[0] != "v3":
        problems.append(f"LeRobot format {info.get('codebase_version')} (need v3.x)")
    if info.get("fps") != round(1 / (C.TIMESTEP * C.N_SUBSTEPS)):
        problems.append(f"fps {info.get('fps')} (the env runs at 40 Hz)")
    for key in (F.STATE, F.ENV_STATE, F.NEXT_STATE, F.NEXT_ENV_STATE, F.ACTION, F.REWARD, F.DONE, F.TRUNCATED):
        if key not in feats:
            problems.append(f"missing feature {key!r}")
    for key, names in ((F.STATE, F.STATE_NAMES), (F.ENV_STATE, F.ENV_STATE_NAMES)):
        if key in feats and feats[key].get("names") != list(names):
            problems.append(f"{key} layout {feats[key].get('names')} differs from the env's {names}")
    if F.ACTION in feats and list(feats[F.ACTION]["shape"]) != [C.ACTION_DIM]:
        problems.append(f"action shape {feats[F.ACTION]['shape']} (env: [{C.ACTION_DIM}])")
    if F.ACTION in feats and feats[F.ACTION].get("names") != list(F.ACTION_NAMES):
        problems.append("action names differ from the env's action layout")
    if mode == "vision" and F.CLIP not in feats:
        problems.append(f"vision training needs {F.CLIP!r} (collect with --clip)")
    elif mode == "vision":
        problems.extend(_clip_mismatch(root))
    stats_path = Path(root) / "meta/stats.json"
    if stats_path.is_file() and F.ACTION in feats:
        stats = json.loads(stats_path.read_text()).get(F.ACTION, {})
        lo, hi = np.min(stats.get("min", [0])), np.max(stats.get("max", [0]))
        if lo < -1.0 - 1e-6 or hi > 1.0 + 1e-6:
            problems.append(f"actions span [{lo:.3f}, {hi:.3f}], not the policy box [-1, 1] (unscaled actions?)")
    if problems:
        raise ReplayBufferError(f"dataset {root} does not match the env: " + "; ".join(problems))
    return info


def _clip_mismatch(root: Path) -> list[str]:
    """The dataset's CLIP features must come from the CLIP this run encodes its own frames with."""
    from envs.perception.clip_flare import clip_identity
    from gpayn_data.metadata import read_collection

    made, here = (read_collection(root) or {}).get("clip"), clip_identity()
    if made is None:
        log.warning("%s does not record which CLIP made its features (made before gpayn recorded it); assuming %s",
                    root, here)
        return []
    if made != here:
        return [f"its CLIP features were made by {made}, this run's CLIP is {here} (set GPAYN_CLIP_WEIGHTS to the "
                "same weights)"]
    return []


def _column(table: pa.Table, key: str, dtype: type | np.dtype) -> np.ndarray:
    """One parquet column as a numpy array: (N,) for scalars, (N, D) for fixed-length vectors."""
    col = table.column(key).combine_chunks()
    if pa.types.is_list(col.type) or pa.types.is_fixed_size_list(col.type):
        return col.flatten().to_numpy(zero_copy_only=False).reshape(len(col), -1).astype(dtype, copy=False)
    return col.to_numpy(zero_copy_only=False).astype(dtype, copy=False)


def load_transitions(root: str | Path | None = None, *, repo_id: str | None = None, mode: ObsMode = "state",
                     device: str | torch.device = "cpu") -> Batch:
    """All transitions of a dataset as one ``Batch`` on ``device`` (is_demo = True).

    The last frame of an episode that ended because the simulation diverged (cause ``sim_unstable``) is dropped: its
    next state is the one MuJoCo reset to, and bootstrapping from it would teach the critic a jump that never
    happens. So is the single frame of an episode whose reset found no reachable grasp (``no_reachable_grasp``:
    nothing was simulated).
    """
    root = Path(root) if root is not None else default_root(repo_id or "")
    check_dataset(root, mode)
    spec = observation_spec(mode)
    files = sorted((root / "data").glob("chunk-*/file-*.parquet"))
    cols = [F.STATE, F.ENV_STATE, F.NEXT_STATE, F.NEXT_ENV_STATE, F.ACTION, F.REWARD, F.DONE, F.TRUNCATED,
            "episode_index", "index"]
    if mode == "vision":
        cols.append(F.CLIP)
    table = pq.read_table(files, columns=cols)
    order = np.argsort(_column(table, "index", np.int64), kind="stable")
    # The stored robot and world state, back in the env's record layout; the mode picks its elements from it.
    state = F.record(_column(table, F.STATE, np.float32), _column(table, F.ENV_STATE, np.float32))[order]
    next_state = F.record(_column(table, F.NEXT_STATE, np.float32), _column(table, F.NEXT_ENV_STATE, np.float32))[order]
    action = _column(table, F.ACTION, np.float32)[order]
    reward = _column(table, F.REWARD, np.float32).reshape(-1)[order]
    done = _column(table, F.DONE, bool).reshape(-1)[order]
    truncated = _column(table, F.TRUNCATED, bool).reshape(-1)[order]
    episode = _column(table, "episode_index", np.int64)[order]
    last = np.r_[episode[1:] != episode[:-1], True]
    if mode == "vision":
        clip = _column(table, F.CLIP, np.float32)[order]
        flare = flare_from_episode_embeddings(clip, np.r_[True, episode[1:] != episode[:-1]])
        # The next frame's Flare is the next observation's; at an episode's last frame it is its own (documented).
        nxt = np.where(last, np.arange(len(flare)), np.arange(len(flare)) + 1)
        obs, next_obs = spec.from_record(state, flare), spec.from_record(next_state, flare[nxt])
    else:
        obs, next_obs = spec.from_record(state), spec.from_record(next_state)
    keep = np.ones(len(obs), dtype=bool)
    cause_of = _episode_causes(root)
    if cause_of is not None:
        cause = np.asarray([cause_of.get(int(e), "") for e in episode], dtype=object)
        keep &= ~(last & np.isin(cause, UNLEARNABLE_CAUSES))
    if not keep.all():
        log.info("dropped %d end frames of diverged simulations or unreachable grasps", int((~keep).sum()))
    dev = torch.device(device)

    def t(a: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(np.ascontiguousarray(a[keep])).to(dev)

    if obs.shape[1] != spec.dim:
        raise ReplayBufferError(f"built {obs.shape[1]}-d observations, the policy expects {spec.dim}")
    return Batch(t(obs), t(action), t(reward), t(next_obs), t(done), t(truncated),
                 torch.ones(int(keep.sum()), dtype=torch.bool, device=dev))


def _episode_causes(root: Path) -> dict[int, str] | None:
    """Episode index -> its end cause, from ``meta/episodes``; None (and a warning) when a LeRobot tool dropped it."""
    try:
        table = episodes(root=root)
    except DatasetError as e:
        log.warning("no episode causes (%s): no end frame is dropped", e)
        return None
    return {int(k): str(c) for k, c in zip(table["episode_index"], table["cause"], strict=True)}


def fill_buffer(buffer: ReplayBuffer, demos: Batch) -> None:
    """Copy demo transitions into a buffer in one column-wise write."""
    buffer.add_batch(demos.obs, demos.action, demos.reward, demos.next_obs, demos.terminated, demos.truncated,
                     is_demo=True)
