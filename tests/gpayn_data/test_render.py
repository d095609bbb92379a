"""Episodes rendered by exact replay: the video holds the whole episode, and a replay that diverges says where."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest

from gpayn_data.collect import main as collect
from gpayn_data.render import ReplayDivergence, load_episode, main, replay

os.environ.setdefault("HF_HUB_OFFLINE", "1")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("render") / "tiny"
    assert collect(["--repo", "local/tiny", "--root", str(root), "--generator", "true_pose", "--episodes", "2",
                    "--max-episode-steps", "30"]) == 0
    return root


def test_render_writes_an_annotated_mp4_of_the_whole_episode(tiny: Path, tmp_path: Path) -> None:
    import av

    assert main(["local/tiny", "--root", str(tiny), "--episode", "1", "--camera", "both", "--stride", "5",
                 "--out", str(tmp_path)]) == 0
    with av.open(str(tmp_path / "episode_000001_both.mp4")) as c:
        frames = [f.to_ndarray(format="rgb24") for f in c.decode(c.streams.video[0])]
    assert len(frames) == 30 // 5 + 1  # steps 0, 5, ..., 25 and the final state
    assert frames[0].shape == (360, 960, 3)
    assert frames[0][:10].mean() < frames[0][40:].mean()  # the black caption band on top
    assert not np.array_equal(frames[0], frames[-1])  # the scene moved


def test_a_replay_that_diverges_names_the_step(tiny: Path) -> None:
    ep = load_episode(tiny, 0)
    states = ep.states.copy()
    states[3, 0] += 1e-3
    with pytest.raises(ReplayDivergence, match="episode 0 diverges from its stored states at step 3"):
        replay(dataclasses.replace(ep, states=states))
    assert replay(ep)["cause"] == ep.cause  # the unchanged episode replays to its recorded end


def test_render_bad_input_exits_2(tiny: Path, tmp_path: Path, capsys) -> None:
    assert main(["local/tiny", "--root", str(tiny), "--episode", "7", "--out", str(tmp_path)]) == 2
    assert "episodes 0..1" in capsys.readouterr().err
    assert main(["local/none", "--root", str(tmp_path / "none"), "--all"]) == 2
