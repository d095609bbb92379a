"""CLIP + Flare: batched encoding, the reference's stacking order, and the vision observation of the real env."""

from __future__ import annotations

import numpy as np
import pytest

from envs.perception.clip_flare import EMBED_DIM, FLARE_DIM, ClipEncoder, FlareStack


@pytest.fixture(scope="module")
def encoder() -> ClipEncoder:
    return ClipEncoder()


def test_flare_stacking_follows_the_reference() -> None:
    f0, f1, f2 = (np.full(3, v, np.float32) for v in (1.0, 2.0, 4.0))
    st = FlareStack()
    np.testing.assert_array_equal(st.reset(f0), np.concatenate([f0, 0 * f0, f0, 0 * f0, f0]))
    np.testing.assert_array_equal(st.push(f1), np.concatenate([f0, 0 * f0, f0, f0 - f1, f1]))
    np.testing.assert_array_equal(st.push(f2), np.concatenate([f0, f0 - f1, f1, f1 - f2, f2]))


def test_offline_fallback_says_which_weights(encoder: ClipEncoder) -> None:
    from envs.perception.clip_flare import FALLBACK, clip_identity

    assert encoder.source in (FALLBACK, "pretrained:openai") or encoder.source.startswith("file:")
    assert encoder.source == clip_identity()  # what datasets and checkpoints record, without loading a model


def test_missing_weights_file_is_a_clear_error(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="CLIP weights file not found"):
        ClipEncoder(weights=str(tmp_path / "missing.pt"))


def test_batched_encoding_equals_one_by_one(encoder: ClipEncoder) -> None:
    rng = np.random.default_rng(0)
    images = rng.integers(0, 255, (3, 480, 640, 3), dtype=np.uint8)
    batch = encoder.encode(images)
    single = np.stack([encoder.encode(im)[0] for im in images])
    assert batch.shape == (3, EMBED_DIM)
    np.testing.assert_allclose(batch, single, atol=1e-3)
    assert not np.allclose(batch[0], batch[1])


@pytest.mark.render
def test_vision_observation_of_the_env() -> None:
    from envs import ICubGraspEnv

    env = ICubGraspEnv(obs_mode="vision", include_images=True)
    obs, _ = env.reset(seed=0)
    assert obs["flare"].shape == (FLARE_DIM,) and obs["image"].shape == (480, 640, 3)
    f0 = obs["flare"][:EMBED_DIM]
    np.testing.assert_array_equal(obs["flare"][EMBED_DIM:2 * EMBED_DIM], 0.0)
    np.testing.assert_array_equal(obs["flare"][4 * EMBED_DIM:], f0)
    assert obs["image"].std() > 5  # a real rendered scene, not a blank frame
    obs2 = env.step(np.zeros(15, np.float32))[0]
    np.testing.assert_array_equal(obs2["flare"][:EMBED_DIM], f0)
    assert env.observation_space.contains(obs2)
    env.close()
