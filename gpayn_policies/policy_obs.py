"""Vector-env observations -> the policy's flat vectors, for training and evaluation alike.

``state`` (and any Box env): the observation spec's ``flatten`` on the whole batch. ``vision``: the envs return
their head images instead of running CLIP themselves (``encode_clip=False``); here every image of a vector step
(the new observations and, under auto-reset, the final observations of finished episodes) goes through CLIP in one
batched forward on the training device, and one ``FlareStack`` keeps the t-1, t-2 embeddings of all envs.
"""

from __future__ import annotations

import numpy as np

from envs.observation import ObservationSpec
from envs.perception.flare import FlareStack


class PolicyObservation:
    """Stateful (Flare history) converter for one vector env of ``n`` envs."""

    def __init__(self, spec: ObservationSpec | None, clip_encoder: object | None = None) -> None:
        self.spec = spec
        self.clip = clip_encoder
        self.flare = FlareStack() if clip_encoder is not None else None
        self._last_flare: np.ndarray | None = None  # the Flare rows last returned (rows a masked reset keeps)

    def _flat(self, obs: dict[str, np.ndarray] | np.ndarray, flare: np.ndarray | None) -> np.ndarray:
        if self.spec is None:  # a plain Box env
            return np.asarray(obs, dtype=np.float32)
        if flare is not None:
            obs = {**obs, "flare": flare}
        return self.spec.flatten(obs)

    def _encode(self, images: list[np.ndarray]) -> np.ndarray:
        return self.clip.encode(np.stack(images))  # type: ignore[union-attr]

    def reset(self, obs: dict[str, np.ndarray] | np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Observations at episode starts (all envs, or the rows in ``mask``; other rows are returned unchanged
        but their Flare history is kept)."""
        flare = None
        if self.flare is not None:
            emb = self._encode(list(obs["image"]))
            flare = self.flare.reset(emb, mask)
            if mask is not None and self._last_flare is not None:
                flare = np.where(mask[:, None], flare, self._last_flare)
            self._last_flare = flare
        return self._flat(obs, flare)

    def step(self, obs: dict[str, np.ndarray] | np.ndarray, done: np.ndarray,
             final_obs: list | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """(next flat observations, flat final observations of the ``done`` rows or None).

        Under auto-reset the ``done`` rows of ``obs`` already start new episodes and ``final_obs[i]`` holds the
        episode's last observation; without it (``final_obs=None``) ``done`` rows are simply advanced.
        """
        done_rows = np.flatnonzero(done) if final_obs is not None else np.array([], dtype=np.int64)
        finals = [final_obs[i] for i in done_rows] if final_obs is not None else []
        flare = final_flare = None
        if self.flare is not None:
            emb = self._encode(list(obs["image"]) + [f["image"] for f in finals])
            cur, fin = emb[: len(done)], emb[len(done):]
            if len(done_rows):
                final_flare = self.flare.peek(fin, done_rows)
            flare = self.flare.push(cur)
            if len(done_rows):  # those rows start new episodes
                flare = np.where(done[:, None], self.flare.reset(cur, done), flare)
            self._last_flare = flare
        next_flat = self._flat(obs, flare)
        if not len(done_rows):
            return next_flat, None
        if self.spec is None:
            return next_flat, np.stack([np.asarray(f, dtype=np.float32) for f in finals])
        stacked = {k: np.stack([f[k] for f in finals]) for k in self.spec.keys if k != "flare"}
        return next_flat, self._flat(stacked, final_flare)
