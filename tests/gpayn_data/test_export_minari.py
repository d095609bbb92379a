"""``gpayn_data.export_minari``: a gpayn dataset as a Minari dataset whose every transition is ours, whose env spec
recovers the world that replays it (also the way d3rlpy's ``get_minari`` uses it), and which torchrl's
``MinariExperienceReplay`` reads (HDF5)."""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pyarrow.parquet as pq
import pytest

from envs.flat_env import ICubGraspFlatEnv
from envs.observation import observation_spec
from gpayn_data import features as F
from gpayn_data.collect import main as collect
from gpayn_data.export_minari import INSTALL_HINT, main
from gpayn_data.metadata import episodes

minari = pytest.importorskip("minari", reason="minari is an optional extra (pip install -e '.[minari]')")
os.environ.setdefault("HF_HUB_OFFLINE", "1")
STEPS = 15
DATASET_ID = "gpayn/004_sugar_box-true_pose-v0"


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("minari") / "demos"
    assert collect(["--repo", "local/demos", "--root", str(root), "--generator", "true_pose", "--episodes", "2",
                    "--max-episode-steps", str(STEPS)]) == 0
    return root


@pytest.fixture(scope="module")
def minari_root(demos: Path) -> Path:
    root = demos.parent / "minari_datasets"
    assert main(["local/demos", "--root", str(demos), "--dataset-id", DATASET_ID, "--minari-root", str(root)]) == 0
    return root


@pytest.fixture
def exported(minari_root: Path, monkeypatch: pytest.MonkeyPatch):  # noqa: ANN201 - a MinariDataset
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(minari_root))
    return minari.load_dataset(DATASET_ID)


def _ours(demos: Path) -> list[dict[str, np.ndarray]]:
    """Per episode: the stored columns, and the observations as the export must have them (T + 1)."""
    frames = pq.read_table(sorted((demos / "data").glob("*/*.parquet"))).to_pandas()
    spec, out = observation_spec("state"), []
    for index in sorted(set(frames["episode_index"])):
        ep = frames[frames["episode_index"] == index].sort_values("frame_index")
        col = {k: np.stack(ep[k].to_numpy()).reshape(len(ep), -1) for k in ep.columns if k.startswith(("obs", "next",
                                                                                                      "action"))}
        records = F.record(np.concatenate([col[F.STATE], col[F.NEXT_STATE][-1:]]),
                           np.concatenate([col[F.ENV_STATE], col[F.NEXT_ENV_STATE][-1:]]))
        out.append({**col, "observations": spec.from_record(records)})
    return out


def test_every_transition_is_ours(exported, demos: Path) -> None:  # noqa: ANN001
    ours, table = _ours(demos), episodes(root=demos)
    assert exported.total_episodes == 2 and exported.total_steps == 2 * STEPS
    assert exported.storage.metadata["data_format"] == "arrow"
    assert exported.observation_space == observation_spec("state").box_space()
    seeds = [m["seed"] for m in exported.storage.get_episode_metadata(exported.episode_indices)]
    assert seeds == list(table["seed"])
    for ep, mine in zip(exported.iterate_episodes(), ours, strict=True):
        np.testing.assert_array_equal(ep.observations, mine["observations"])
        assert ep.observations.shape == (STEPS + 1, 42) and ep.observations.dtype == np.float32
        np.testing.assert_array_equal(ep.actions, mine[F.ACTION])
        np.testing.assert_array_equal(ep.rewards, mine[F.REWARD][:, 0])
        np.testing.assert_array_equal(ep.terminations, mine[F.DONE][:, 0])
        np.testing.assert_array_equal(ep.truncations, mine[F.TRUNCATED][:, 0])
        np.testing.assert_array_equal(ep.infos["success"], np.concatenate([[False], mine[F.SUCCESS][:, 0]]))
    assert ep.truncations[-1] and not ep.terminations.any()


def test_the_recovered_env_replays_the_episodes(exported) -> None:  # noqa: ANN001
    """``recover_environment`` builds our flat env with the dataset's cap, a plain Env (d3rlpy's ``get_minari`` keeps
    ``env.unwrapped`` under a ``TimeLimit`` of ``env.spec.max_episode_steps``); reset with an episode's seed and fed
    its actions, that env gives the episode's observations, rewards and ends again."""
    recovered = exported.recover_environment()
    assert isinstance(recovered.unwrapped, ICubGraspFlatEnv)
    assert recovered.spec.max_episode_steps == STEPS and recovered.spec.kwargs["max_episode_steps"] == STEPS
    # what d3rlpy's get_minari hands out (d3rlpy itself pins gymnasium 1.0 and is not installed here)
    env = gym.wrappers.TimeLimit(recovered.unwrapped, max_episode_steps=recovered.spec.max_episode_steps)
    try:
        assert env.observation_space == exported.observation_space
        (meta,) = exported.storage.get_episode_metadata([1])
        ep = next(iter(exported.iterate_episodes([1])))
        obs, _ = env.reset(seed=meta["seed"])
        np.testing.assert_array_equal(obs, ep.observations[0])
        for t, action in enumerate(ep.actions):
            obs, reward, terminated, truncated, _ = env.step(action)
            np.testing.assert_array_equal(obs, ep.observations[t + 1], err_msg=f"step {t}")
            assert (np.float32(reward), terminated, truncated) == (ep.rewards[t], ep.terminations[t],
                                                                   ep.truncations[t])
    finally:
        env.close()


@pytest.fixture(scope="module")
def torchrl_replay(demos: Path, tmp_path_factory):  # noqa: ANN201 - a torchrl MinariExperienceReplay
    """The export read by torchrl's ``MinariExperienceReplay``, which (torchrl 0.14) reads Minari's HDF5 files only
    (``main_data.hdf5``), hence ``--data-format hdf5``."""
    pytest.importorskip("h5py", reason="the hdf5 format needs h5py")
    replay = pytest.importorskip("torchrl.data.datasets.minari_data", reason="torchrl is not installed")
    root = tmp_path_factory.mktemp("torchrl")
    dataset_id = "gpayn/004_sugar_box-true_pose-v1"
    assert main(["local/demos", "--root", str(demos), "--dataset-id", dataset_id, "--minari-root", str(root / "m"),
                 "--data-format", "hdf5"]) == 0
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root / "m"))
        return replay.MinariExperienceReplay(dataset_id, batch_size=4, root=root / "rb", load_from_local_minari=True)


def test_torchrl_minari_experience_replay_reads_an_hdf5_export(torchrl_replay) -> None:  # noqa: ANN001
    td = torchrl_replay[:]
    assert len(torchrl_replay) == 2 * STEPS
    assert td["observation"].shape == td["next", "observation"].shape == (2 * STEPS, 42)
    assert td["action"].shape == (2 * STEPS, 15)
    for key in ("reward", "terminated", "truncated", "done"):
        assert td["next", key].shape == (2 * STEPS, 1)
    assert torchrl_replay.sample().batch_size == (4,)


@pytest.mark.xfail(strict=True, reason="torchrl 0.11.1-0.14.1 and its main branch (since pytorch/rl PR #3106) fill an "
                   "in-memory TensorDict and then memmap_like() it, a contentless copy: every value it serves is 0. "
                   "Strict: this starts failing (XPASS) once torchrl fixes it")
def test_torchrl_minari_experience_replay_serves_our_transitions(torchrl_replay, demos: Path) -> None:  # noqa: ANN001
    td, ours = torchrl_replay[:], _ours(demos)
    np.testing.assert_array_equal(td["episode"].numpy(), np.repeat([0, 1], STEPS))
    np.testing.assert_array_equal(td["observation"].numpy(), np.concatenate([o["observations"][:-1] for o in ours]))
    np.testing.assert_array_equal(td["next", "observation"].numpy(),
                                  np.concatenate([o["observations"][1:] for o in ours]))
    np.testing.assert_array_equal(td["action"].numpy(), np.concatenate([o[F.ACTION] for o in ours]))
    np.testing.assert_array_equal(td["next", "reward"].numpy(), np.concatenate([o[F.REWARD] for o in ours]))
    np.testing.assert_array_equal(td["next", "terminated"].numpy(), np.concatenate([o[F.DONE] for o in ours]))
    np.testing.assert_array_equal(td["next", "truncated"].numpy(), np.concatenate([o[F.TRUNCATED] for o in ours]))


def test_the_cli_says_what_it_wrote_in_one_line(demos: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    root = tmp_path / "minari"
    assert main(["local/demos", "--root", str(demos), "--dataset-id", "gpayn/demos-proprio-v0", "--minari-root",
                 str(root), "--obs", "proprio"]) == 0
    out = capsys.readouterr().out
    assert out == (f"wrote Minari dataset gpayn/demos-proprio-v0: 2 episodes, {2 * STEPS} steps, proprio observation "
                   f"(23), to {root.resolve() / 'gpayn/demos-proprio-v0'}\n")


def _refused(capsys: pytest.CaptureFixture, argv: list[str], match: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.match(match, err), err


def test_an_existing_minari_dataset_is_never_overwritten(demos: Path, minari_root: Path,
                                                          capsys: pytest.CaptureFixture) -> None:
    before = sorted(p.stat().st_mtime_ns for p in (minari_root / DATASET_ID).rglob("*"))
    _refused(capsys, ["local/demos", "--root", str(demos), "--dataset-id", DATASET_ID, "--minari-root",
                      str(minari_root)], rf"^error: Minari dataset {DATASET_ID} already exists at .*minari delete")
    assert sorted(p.stat().st_mtime_ns for p in (minari_root / DATASET_ID).rglob("*")) == before


def test_bad_input_gets_one_line_and_exit_2(demos: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    base = ["local/demos", "--root", str(demos), "--minari-root", str(tmp_path / "m")]
    _refused(capsys, [*base, "--dataset-id", "no version"], r"^error: --dataset-id 'no version' is not a Minari")
    _refused(capsys, ["local/none", "--root", str(tmp_path / "none"), "--dataset-id", "gpayn/x-v0"],
             r"^error: no dataset at .*none")
    (tmp_path / "lerobot/meta").mkdir(parents=True)
    (tmp_path / "lerobot/meta/info.json").write_text('{"total_episodes": 0, "features": {}}')
    _refused(capsys, ["local/lerobot", "--root", str(tmp_path / "lerobot"), "--dataset-id", "gpayn/x-v0"],
             r"^error: .*lerobot")
    assert not (tmp_path / "m/gpayn/x-v0").exists()


def test_a_dataset_of_two_objects_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    root = tmp_path / "two"
    assert collect(["--repo", "local/two", "--root", str(root), "--generator", "true_pose", "--episodes", "2",
                    "--object", "004_sugar_box,010_potted_meat_can", "--max-episode-steps", "2"]) == 0
    capsys.readouterr()
    _refused(capsys, ["local/two", "--root", str(root), "--dataset-id", "gpayn/two-v0", "--minari-root",
                      str(tmp_path / "m")],
             r"^error: .* mixes 2 object x generator pairs \(004_sugar_box/true_pose, 010_potted_meat_can/true_pose\)")


def test_without_minari_the_cli_says_how_to_install_it(demos: Path, tmp_path: Path, capsys: pytest.CaptureFixture,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "minari", None)  # ``import minari`` raises ImportError
    _refused(capsys, ["local/demos", "--root", str(demos), "--dataset-id", "gpayn/x-v0", "--minari-root",
                      str(tmp_path)], "^error: " + re.escape(INSTALL_HINT) + "$")
