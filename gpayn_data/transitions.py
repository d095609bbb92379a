"""The dataset contract for learning, stated once: where a gpayn LeRobot v3.0 dataset keeps its frames, how it is
checked against the env, how columns are read, and how a policy observation is rebuilt from the stored frames.

Layout of a dataset ``<root>/`` (LeRobot v3.0; ``gpayn_data.writer`` writes it)::

    meta/info.json           codebase version, fps, the feature schema (``features.dataset_features``), counts
    meta/stats.json          per-feature min / max / mean / std (the action range is checked against [-1, 1])
    meta/episodes/...        LeRobot's per-episode table + the ``gpayn/*`` columns (``metadata.episodes``)
    meta/gpayn_collection.json  the collection record (seed, generator, which CLIP made ``observation.clip``)
    data/chunk-*/file-*.parquet  the frames: one row per transition, ``index`` is its global position

A frame holds ``observation.state`` (robot, 32) + ``observation.environment_state`` (world, 13), the action, and the
outcome of the action (``next.*``). The two state parts concatenated are the env's *record*; a policy observation
mode (``envs.observation``: state, proprio, vision) picks its elements from it by name. Vision mode appends the Flare
stack, rebuilt here per episode from the recorded per-frame CLIP embeddings (``observation.clip``, 512) with the
env's own rule (``envs.perception.flare``), so a policy trained on a dataset sees what it sees when acting.

Everything here is numpy: ``gpayn_policies`` turns ``Transitions`` into its tensors and never opens these files.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from envs import constants as C
from envs.observation import ObsMode, observation_spec
from envs.perception.flare import flare_from_episode_embeddings
from envs.reward import UNLEARNABLE_CAUSES
from gpayn_data import features as F
from gpayn_data.integrity import require_intact
from gpayn_data.metadata import DatasetError, default_root, episodes, read_collection, require_current_format

log = logging.getLogger(__name__)

INFO_FILE = "meta/info.json"
STATS_FILE = "meta/stats.json"
DATA_FILES = "data/chunk-*/file-*.parquet"
"""Glob of the frame files under the dataset root."""
INDEX, EPISODE_INDEX = "index", "episode_index"
"""LeRobot's per-frame columns: the global frame position and the episode a frame belongs to."""
TRANSITION_KEYS = (F.STATE, F.ENV_STATE, F.NEXT_STATE, F.NEXT_ENV_STATE, F.ACTION, F.REWARD, F.DONE, F.TRUNCATED)
"""The features every training dataset holds (vision mode also needs ``F.CLIP``)."""


# --- layout -----------------------------------------------------------------------------------------------------
def is_dataset(root: str | Path) -> bool:
    """Whether ``root`` holds a LeRobot dataset (its ``meta/info.json``); says nothing about its health."""
    return (Path(root) / INFO_FILE).is_file()


def data_files(root: str | Path) -> list[Path]:
    """The frame files of a dataset, in chunk/file order."""
    return sorted(Path(root).glob(DATA_FILES))


def read_info(root: str | Path) -> dict:
    """``meta/info.json`` as a dict (``DatasetError`` when there is none)."""
    path = Path(root) / INFO_FILE
    if not path.is_file():
        raise DatasetError(f"no LeRobot dataset at {root} ({INFO_FILE} missing)")
    return json.loads(path.read_text())


# --- validation ---------------------------------------------------------------------------------------------------
def check_dataset(root: str | Path, mode: ObsMode) -> dict:
    """Check that a dataset can train a ``mode`` policy for this env; returns its ``info.json``.

    First the files themselves (``integrity.require_intact``: every file opens, the counts agree) and the gpayn
    format, then the contract: LeRobot v3, the env's 40 Hz, every transition feature with the env's element names,
    the action's shape and names, actions inside [-1, 1] (``stats.json``), and for vision the CLIP features, made by
    the CLIP this machine encodes with. Raises ``DatasetError`` listing every mismatch at once.
    """
    root = Path(root)
    if not is_dataset(root):
        raise DatasetError(f"no LeRobot dataset at {root} ({INFO_FILE} missing)")
    require_intact(root)  # every file opens and the counts agree, before anything reads the frames
    require_current_format(root)
    info = read_info(root)
    feats = info["features"]
    problems = []
    if info.get("codebase_version", "").split(".")[0] != "v3":
        problems.append(f"LeRobot format {info.get('codebase_version')} (need v3.x)")
    if info.get("fps") != round(1 / (C.TIMESTEP * C.N_SUBSTEPS)):
        problems.append(f"fps {info.get('fps')} (the env runs at 40 Hz)")
    problems += [f"missing feature {key!r}" for key in TRANSITION_KEYS if key not in feats]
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
    stats_path = root / STATS_FILE
    if stats_path.is_file() and F.ACTION in feats:
        stats = json.loads(stats_path.read_text()).get(F.ACTION, {})
        lo, hi = np.min(stats.get("min", [0])), np.max(stats.get("max", [0]))
        if lo < -1.0 - 1e-6 or hi > 1.0 + 1e-6:
            problems.append(f"actions span [{lo:.3f}, {hi:.3f}], not the policy box [-1, 1] (unscaled actions?)")
    if problems:
        raise DatasetError(f"dataset {root} does not match the env: " + "; ".join(problems))
    return info


def _clip_mismatch(root: Path) -> list[str]:
    """The dataset's CLIP features must come from the CLIP this run encodes its own frames with."""
    from envs.perception.clip_flare import clip_identity

    made, here = (read_collection(root) or {}).get("clip"), clip_identity()
    if made is None:
        log.warning("%s does not record which CLIP made its features (made before gpayn recorded it); assuming %s",
                    root, here)
        return []
    if made != here:
        return [f"its CLIP features were made by {made}, this run's CLIP is {here} (set GPAYN_CLIP_WEIGHTS to the "
                "same weights)"]
    return []


# --- column reads -------------------------------------------------------------------------------------------------
def _column(table: pa.Table, key: str, dtype: type | np.dtype) -> np.ndarray:
    """One parquet column as a numpy array: (N,) for scalars, (N, D) for fixed-length vectors."""
    col = table.column(key).combine_chunks()
    if pa.types.is_list(col.type) or pa.types.is_fixed_size_list(col.type):
        return col.flatten().to_numpy(zero_copy_only=False).reshape(len(col), -1).astype(dtype, copy=False)
    return col.to_numpy(zero_copy_only=False).astype(dtype, copy=False)


def read_columns(root: str | Path, dtypes: dict[str, type | np.dtype], *, in_order: bool = True
                 ) -> dict[str, np.ndarray]:
    """Columns ``dtypes`` (feature key -> numpy dtype) of every frame in one pass: (N,) for scalars, (N, D) for
    vectors; one-element features such as ``next.reward`` stay (N, 1). ``in_order``: sorted by the global frame
    ``index`` (as LeRobot numbers them), else in file order. Reads the frames without checking the dataset: call
    ``check_dataset`` (or ``integrity.require_intact``) first."""
    files = data_files(root)
    if not files:
        raise DatasetError(f"no dataset parquet files under {root}/data")
    keys = list(dtypes) + ([INDEX] if in_order and INDEX not in dtypes else [])
    table = pq.read_table(files, columns=keys)
    out = {key: _column(table, key, dtype) for key, dtype in dtypes.items()}
    if in_order:
        order = np.argsort(_column(table, INDEX, np.int64), kind="stable")
        out = {key: value[order] for key, value in out.items()}
    return out


# --- policy observations --------------------------------------------------------------------------------------------
def episode_starts(episode: np.ndarray) -> np.ndarray:
    """Bool (N,): the first frame of each episode in frames ordered by ``index``."""
    return np.r_[True, episode[1:] != episode[:-1]]


def episode_ends(episode: np.ndarray) -> np.ndarray:
    """Bool (N,): the last frame of each episode in frames ordered by ``index``."""
    return np.r_[episode[1:] != episode[:-1], True]


def flare_from_clip(clip: np.ndarray, episode: np.ndarray) -> np.ndarray:
    """The Flare stacks (N, 2560) the env shows at each frame, from the recorded CLIP embeddings (N, 512) of frames
    ordered by ``index`` with their episode indices (N,)."""
    return flare_from_episode_embeddings(clip, episode_starts(episode))


def policy_observation(state: np.ndarray, environment_state: np.ndarray, mode: ObsMode,
                       flare: np.ndarray | None = None) -> np.ndarray:
    """Stored ``observation.state`` (..., 32) + ``observation.environment_state`` (..., 13) (+ Flare (..., 2560) in
    vision mode) -> the ``mode`` policy observation (..., dim), exactly as the env's ``flatten`` builds it."""
    return observation_spec(mode).from_record(F.record(state, environment_state), flare)


@dataclass(frozen=True)
class Transitions:
    """A dataset's transitions as float32 / bool numpy arrays of N rows, in frame order; every row is a demo."""

    obs: np.ndarray
    """(N, dim) policy observations before the action."""
    action: np.ndarray
    """(N, A) actions in the policy box [-1, 1]."""
    reward: np.ndarray
    """(N,) rewards of the action."""
    next_obs: np.ndarray
    """(N, dim) policy observations after the action (vision: an episode's last frame reuses its own Flare)."""
    terminated: np.ndarray
    """(N,) the episode ended in a terminal state (no bootstrap)."""
    truncated: np.ndarray
    """(N,) the episode was cut by its time limit after this action (bootstrap from ``next_obs``)."""

    def __len__(self) -> int:
        return len(self.obs)


def load_transitions(root: str | Path | None = None, *, repo_id: str | None = None,
                     mode: ObsMode = "state") -> Transitions:
    """Every transition of a checked dataset (``check_dataset``) with ``mode`` policy observations.

    The last frame of an episode that ended because the simulation diverged (cause ``sim_unstable``) is dropped: its
    next state is the one MuJoCo reset to, and bootstrapping from it would teach the critic a jump that never
    happens. So is the single frame of an episode whose reset found no reachable grasp (``no_reachable_grasp``:
    nothing was simulated).
    """
    root = Path(root) if root is not None else default_root(repo_id or "")
    check_dataset(root, mode)
    spec = observation_spec(mode)
    vectors = {key: np.float32 for key in (F.STATE, F.ENV_STATE, F.NEXT_STATE, F.NEXT_ENV_STATE, F.ACTION)}
    cols = read_columns(root, {**vectors, F.REWARD: np.float32, F.DONE: bool, F.TRUNCATED: bool,
                               EPISODE_INDEX: np.int64, **({F.CLIP: np.float32} if mode == "vision" else {})})
    # The stored robot and world state, back in the env's record layout; the mode picks its elements from it.
    episode = cols[EPISODE_INDEX]
    last = episode_ends(episode)
    flare = next_flare = None
    if mode == "vision":
        flare = flare_from_clip(cols[F.CLIP], episode)
        # The next frame's Flare is the next observation's; at an episode's last frame it is its own (documented).
        next_flare = flare[np.where(last, np.arange(len(flare)), np.arange(len(flare)) + 1)]
    obs = policy_observation(cols[F.STATE], cols[F.ENV_STATE], mode, flare)
    next_obs = policy_observation(cols[F.NEXT_STATE], cols[F.NEXT_ENV_STATE], mode, next_flare)
    if obs.shape[1] != spec.dim:
        raise DatasetError(f"built {obs.shape[1]}-d observations, the policy expects {spec.dim}")
    keep = np.ones(len(obs), dtype=bool)
    cause_of = _episode_causes(root)
    if cause_of is not None:
        cause = np.asarray([cause_of.get(int(e), "") for e in episode], dtype=object)
        keep &= ~(last & np.isin(cause, UNLEARNABLE_CAUSES))
    if not keep.all():
        log.info("dropped %d end frames of diverged simulations or unreachable grasps", int((~keep).sum()))

    def rows(a: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(a[keep])

    return Transitions(rows(obs), rows(cols[F.ACTION]), rows(cols[F.REWARD].reshape(-1)), rows(next_obs),
                       rows(cols[F.DONE].reshape(-1)), rows(cols[F.TRUNCATED].reshape(-1)))


def _episode_causes(root: Path) -> dict[int, str] | None:
    """Episode index -> its end cause, from ``meta/episodes``; None (and a warning) when a LeRobot tool dropped it."""
    try:
        table = episodes(root=root)
    except DatasetError as e:
        log.warning("no episode causes (%s): no end frame is dropped", e)
        return None
    return {int(k): str(c) for k, c in zip(table[EPISODE_INDEX], table["cause"], strict=True)}


def read_actions(root: str | Path) -> np.ndarray:
    """Every frame's action (N, A) in file order (no sorting, no checks: for summaries of a dataset)."""
    return read_columns(root, {F.ACTION: np.float32}, in_order=False)[F.ACTION]
