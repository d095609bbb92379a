"""``python -m gpayn_data.export_minari REPO [--root DIR] --dataset-id gpayn/<object>-<generator>-v0``: a gpayn
dataset as a Minari dataset (arrow format), with the env spec to recover its world.

Each episode becomes one Minari episode: ``observations`` are the flat policy observation of ``--obs`` (default
``state``, 42 values in ``envs.observation.observation_spec("state").names`` order) picked by name from the stored
``observation.state`` + ``observation.environment_state``, one per frame plus the last frame's stored next
observation (T + 1); ``actions``, ``rewards``, ``terminations`` (``next.done``) and ``truncations``
(``next.truncated``) are the stored columns (T); ``infos["success"]`` holds ``next.success`` (T + 1, the first entry
for the reset); the episode's seed is Minari's episode seed. The env spec is ``gpayn/ICubGraspFlat-v0``
(``envs.flat_env``) with the dataset's object, grasp generator and episode cap, so
``minari.load_dataset(ID).recover_environment()`` builds the world the episodes were recorded in, and resetting it
with an episode's seed and applying its actions gives its observations again (tested).

Minari is an optional extra (``pip install -e ".[minari]"``); datasets go to ``--minari-root`` or Minari's own default
(``$MINARI_DATASETS_PATH``, else ``~/.minari/datasets``). One object x generator pair per Minari dataset (one env
spec); an existing Minari dataset id is never overwritten. Exit 2 with one line on bad input.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import json
import os
import re
import shutil
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from envs.errors import GpaynError, cli_main
from gpayn_data import features as F
from gpayn_data.metadata import DatasetError, read_collection

INSTALL_HINT = 'minari is not installed; install it with: pip install -e ".[minari]" (or pip install "minari>=0.5.4")'
DATA_FORMATS = ("arrow", "hdf5")
CHUNK_EPISODES = 100
"""Episodes handed to Minari at a time (the frames of one chunk are in memory at once)."""


def _import_minari():  # noqa: ANN202 - the minari module
    try:
        import minari
    except ImportError:
        raise GpaynError(INSTALL_HINT) from None
    return minari


@contextlib.contextmanager
def _minari_root(root: Path | None) -> Iterator[None]:
    """Minari finds its datasets through ``MINARI_DATASETS_PATH`` only; set it for the duration of the export."""
    if root is None:
        yield
        return
    before = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(Path(root).resolve())
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = before


def flat_env_spec(root: Path, table, obs_mode: str):  # noqa: ANN001, ANN201 - a pandas table -> an EnvSpec
    """The ``gpayn/ICubGraspFlat-v0`` spec of the dataset at ``root``: its one object and generator, its cap."""
    import dataclasses

    import gymnasium as gym

    from envs.flat_env import FLAT_ENV_ID
    from gpayn_data.render import object_source

    pairs = sorted({(str(o), str(g)) for o, g in zip(table["object"], table["grasp_generator"], strict=True)})
    if len(pairs) != 1:
        raise DatasetError(f"{root} mixes {len(pairs)} object x generator pairs ({', '.join(map('/'.join, pairs))}); "
                           "a Minari dataset has one env spec: export one pair per dataset")
    config = (read_collection(root) or {}).get("config", {})
    object_ref, mass = object_source(config, pairs[0][0])
    info = json.loads((root / "meta/info.json").read_text())
    n_action = int(info["features"][F.ACTION]["shape"][0])
    cap = int(config.get("max_episode_steps", 2000))
    kwargs = {"object": object_ref, "object_mass": mass, "grasp_generator": pairs[0][1], "obs_mode": obs_mode,
              "max_episode_steps": cap, "rotation": n_action == 15}
    return dataclasses.replace(gym.spec(FLAT_ENV_ID), kwargs=kwargs, max_episode_steps=cap)


def episode_buffer(root: Path, index: int, seed: int, obs_mode: str):  # noqa: ANN201 - a minari EpisodeBuffer
    """Episode ``index`` as Minari's ``EpisodeBuffer``: T + 1 observations, T actions, rewards, ends."""
    from minari.data_collector.episode_buffer import EpisodeBuffer

    from envs.observation import observation_spec
    from gpayn_data.render import read_episode_frames

    data = read_episode_frames(root, index, [F.STATE, F.ENV_STATE, F.NEXT_STATE, F.NEXT_ENV_STATE, F.ACTION,
                                             F.REWARD, F.DONE, F.TRUNCATED, F.SUCCESS])

    def col(key: str) -> np.ndarray:
        return np.stack(data[key].to_numpy(zero_copy_only=False)).reshape(data.num_rows, -1)

    spec = observation_spec(obs_mode)  # type: ignore[arg-type]
    records = F.record(np.concatenate([col(F.STATE), col(F.NEXT_STATE)[-1:]]),
                       np.concatenate([col(F.ENV_STATE), col(F.NEXT_ENV_STATE)[-1:]]))
    success = np.concatenate([[False], col(F.SUCCESS)[:, 0].astype(bool)])
    return EpisodeBuffer(id=index, seed=seed, observations=spec.from_record(records),
                         actions=col(F.ACTION).astype(np.float32), rewards=col(F.REWARD)[:, 0],
                         terminations=col(F.DONE)[:, 0].astype(bool), truncations=col(F.TRUNCATED)[:, 0].astype(bool),
                         infos={"success": success.tolist()})  # a list: Minari 0.5.4's arrow storage writes a
    # 1-D array info with an empty shape and cannot read it back


def _requirements() -> list[str]:
    """Pins Minari checks on ``recover_environment``: replay is bit-exact for the same MuJoCo and gpayn."""
    from importlib.metadata import PackageNotFoundError, version

    out = []
    for name in ("gpayn", "mujoco"):
        with contextlib.suppress(PackageNotFoundError):
            out.append(f"{name}=={version(name)}")
    return out


def export(root: Path, dataset_id: str, *, obs_mode: str = "state", minari_root: Path | None = None,
           repo_id: str | None = None, data_format: str = "arrow"):  # noqa: ANN201 - a MinariDataset
    """Write the gpayn dataset at ``root`` as the Minari dataset ``dataset_id``; returns it (``MinariDataset``).

    ``data_format``: ``arrow`` (the default, no h5py) or ``hdf5`` (needs h5py: what torchrl's
    ``MinariExperienceReplay`` reads, as of torchrl 0.14)."""
    minari = _import_minari()
    import gymnasium as gym
    from minari.dataset.minari_dataset import parse_dataset_id
    from minari.storage.datasets_root_dir import get_dataset_path

    from envs.errors import InvalidChoiceError
    from envs.flat_env import FLAT_MODES
    from gpayn_data.metadata import episodes

    if obs_mode not in FLAT_MODES:
        raise InvalidChoiceError("observation mode", obs_mode, FLAT_MODES)
    if data_format not in DATA_FORMATS:
        raise InvalidChoiceError("Minari data format", data_format, DATA_FORMATS)
    if data_format == "hdf5" and importlib.util.find_spec("h5py") is None:
        raise GpaynError('the hdf5 format needs h5py; install it with: pip install "minari[hdf5]" (or pip install '
                         "h5py), or export as arrow")
    try:
        parse_dataset_id(dataset_id)
    except (ValueError, TypeError):  # TypeError: minari's parser takes the version for granted
        raise GpaynError(f"--dataset-id {dataset_id!r} is not a Minari dataset id: give namespace/name-vN, e.g. "
                         "gpayn/004_sugar_box-superquadric-v0") from None
    table = episodes(root=root)
    if table.empty:
        raise DatasetError(f"{root} holds no episodes")
    spec = flat_env_spec(root, table, obs_mode)
    with _minari_root(minari_root):
        target = get_dataset_path(dataset_id)
        if target.exists():
            raise FileExistsError(f"Minari dataset {dataset_id} already exists at {target}; choose another version "
                                  f"or delete it (minari delete {dataset_id})")
        # gym.make builds the world once: a bad object fails here, before anything is written
        with contextlib.closing(gym.make(spec)) as env, warnings.catch_warnings():
            for advice in ("`code_permalink` is set to None", "`author_email` is set to None"):
                warnings.filterwarnings("ignore", message=re.escape(advice), category=UserWarning)
            seeds = [int(s) for s in table["seed"]]
            dataset = None
            try:
                for start in range(0, len(seeds), CHUNK_EPISODES):
                    chunk = [episode_buffer(root, i, seeds[i], obs_mode)
                             for i in range(start, min(start + CHUNK_EPISODES, len(seeds)))]
                    if dataset is None:
                        dataset = minari.create_dataset_from_buffers(
                            dataset_id, chunk, env=env, eval_env=spec, algorithm_name="gpayn scripted demonstrator",
                            author={"gpayn"}, description=_description(repo_id or str(root), obs_mode, spec.kwargs),
                            data_format=data_format, requirements=_requirements())
                    else:
                        dataset.update_dataset_from_buffer(chunk)
            except BaseException:  # no half-written Minari dataset left behind (Ctrl-C included)
                shutil.rmtree(target, ignore_errors=True)
                raise
    return dataset


def _description(source: str, obs_mode: str, kwargs: dict) -> str:
    from envs.observation import observation_spec

    names = observation_spec(obs_mode).names  # type: ignore[arg-type]
    return (f"gpayn demonstrations of {kwargs['object']} / {kwargs['grasp_generator']} exported from the LeRobot "
            f"dataset {source}. Observation: gpayn's '{obs_mode}' vector ({len(names)}: {', '.join(names)}).")


@cli_main(usage=(OSError,))
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gpayn_data.export_minari", description=__doc__.splitlines()[0])
    ap.add_argument("repo", help="dataset repo id, e.g. local/icub_sugar")
    ap.add_argument("--root", type=Path, default=None, help="dataset directory (default datasets/<repo>)")
    ap.add_argument("--dataset-id", required=True,
                    help="Minari dataset id to write, e.g. gpayn/004_sugar_box-superquadric-v0")
    ap.add_argument("--minari-root", type=Path, default=None,
                    help="Minari datasets folder (default $MINARI_DATASETS_PATH, else ~/.minari/datasets)")
    ap.add_argument("--obs", choices=("state", "proprio"), default="state",
                    help="observation vector: state (42, the default) or proprio (the paper's 23)")
    ap.add_argument("--data-format", choices=DATA_FORMATS, default="arrow",
                    help="Minari storage: arrow (default, no h5py) or hdf5 (needs h5py; what torchrl reads)")
    a = ap.parse_args(argv)
    from gpayn_data.inspect import resolve_root

    root = resolve_root(a.repo, a.root)
    from gpayn_data.integrity import require_intact

    require_intact(root)
    dataset = export(root, a.dataset_id, obs_mode=a.obs, minari_root=a.minari_root, repo_id=a.repo,
                     data_format=a.data_format)
    with _minari_root(a.minari_root):
        from minari.storage.datasets_root_dir import get_dataset_path

        where = get_dataset_path(a.dataset_id)
    print(f"wrote Minari dataset {a.dataset_id}: {dataset.total_episodes} episodes, {dataset.total_steps} steps, "
          f"{a.obs} observation ({dataset.observation_space.shape[0]}), to {where}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
