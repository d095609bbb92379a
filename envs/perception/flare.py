"""Flare stacking of CLIP embeddings (the reference's temporal feature), one vectorised rule for env and datasets.

flare(t) = [f_{t-2}, f_{t-2} - f_{t-1}, f_{t-1}, f_{t-1} - f_t, f_t]: differences are previous minus current, as in
the reference. At an episode's first frame f_{t-1} = f_{t-2} = f_t (so the stack is [f0, 0, f0, 0, f0]); at its
second f_{t-2} = f_{t-1}. ``flare`` takes arrays with any leading axes, so a vector of envs, a batch of dataset
frames and a single env all go through the same function.
"""

from __future__ import annotations

import numpy as np

EMBED_DIM = 512
"""CLIP ViT-B/32 projected image embedding size."""
FLARE_DIM = 5 * EMBED_DIM


def flare(f2: np.ndarray, f1: np.ndarray, f0: np.ndarray) -> np.ndarray:
    """Flare stack (..., 2560) of the embeddings at t-2, t-1 and t (each (..., 512))."""
    return np.concatenate([f2, f2 - f1, f1, f1 - f0, f0], axis=-1).astype(np.float32, copy=False)


class FlareStack:
    """The last two embeddings of one episode ((512,) arrays) or of parallel episodes ((N, 512)); ``reset`` and
    ``push`` return their Flare stacks."""

    def __init__(self) -> None:
        self._f2: np.ndarray | None = None
        self._f1: np.ndarray | None = None

    def reset(self, f0: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Start new episodes with first embeddings ``f0`` (rows where ``mask`` is True when given)."""
        f0 = np.asarray(f0, dtype=np.float32)
        if mask is None or self._f1 is None:
            self._f2, self._f1 = f0.copy(), f0.copy()
        else:
            self._f2[mask], self._f1[mask] = f0[mask], f0[mask]
        return flare(f0, f0, f0)

    def push(self, f0: np.ndarray) -> np.ndarray:
        """Advance every episode by one frame with embeddings ``f0``."""
        if self._f1 is None:
            raise RuntimeError("FlareStack.push before reset")
        f0 = np.asarray(f0, dtype=np.float32)
        out = flare(self._f2, self._f1, f0)
        self._f2, self._f1 = self._f1, f0.copy()
        return out

    def peek(self, f0: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """The stack ``push`` would return (for ``rows`` of a batch), without advancing: an episode's final frame
        under auto-reset."""
        if self._f1 is None:
            raise RuntimeError("FlareStack.peek before reset")
        f2, f1 = (self._f2, self._f1) if rows is None else (self._f2[rows], self._f1[rows])
        return flare(f2, f1, np.asarray(f0, dtype=np.float32))


def flare_from_episode_embeddings(clip: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
    """Flare stacks (N, 2560) of per-frame embeddings (N, 512) of concatenated episodes (``episode_start`` marks
    each episode's first frame): the env's rule applied column-wise."""
    idx = np.arange(len(clip))
    start = np.maximum.accumulate(np.where(episode_start, idx, 0))
    return flare(clip[np.maximum(idx - 2, start)], clip[np.maximum(idx - 1, start)], clip)
