"""CLIP ViT-B/32 image embeddings (open-clip-torch); the Flare stacking of t, t-1, t-2 is in ``flare.py``.

Weights, in order: an explicit file, the ``GPAYN_CLIP_WEIGHTS`` file, the usual open_clip "openai" download
(skipped when ``HF_HUB_OFFLINE=1`` or the hub is unreachable), else the same architecture with random weights drawn
from a fixed seed (``FALLBACK_SEED``), so every process that falls back builds the same network. ``ClipEncoder.source``
(and ``clip_identity``, which tells it without loading a model) names the CLIP: ``file:<path>#sha256=<hash>``,
``pretrained:openai`` or ``random-init:seed=0``; datasets and checkpoints record it and refuse to mix features of two
CLIPs. Embeddings are the projected 512-d image features, not L2-normalised (as the reference); images are encoded in
one batched forward pass.
"""

from __future__ import annotations

import hashlib
import logging
import os
import socket
from functools import cache
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import torch
import torch.nn.functional as F

from envs.perception.flare import EMBED_DIM, FLARE_DIM, FlareStack

__all__ = ["ARCH", "EMBED_DIM", "FLARE_DIM", "ClipEncoder", "FlareStack"]

log = logging.getLogger(__name__)

ARCH = "ViT-B-32"
_MEAN = (0.48145466, 0.4578275, 0.40821073)
_STD = (0.26862954, 0.26130258, 0.27577711)


def _hub_reachable(timeout: float = 2.0) -> bool:
    """Fast probe of the model hub, so an offline machine does not sit through the hub client's retry back-off."""
    if os.environ.get("HF_HUB_OFFLINE", "0") in ("1", "true", "True"):
        return False
    host = urlparse(os.environ.get("HF_ENDPOINT", "https://huggingface.co")).hostname or "huggingface.co"
    try:
        socket.create_connection((host, 443), timeout=timeout).close()
    except OSError:
        return False
    return True


FALLBACK_SEED = 0
"""Seed of the random-init fallback: the offline CLIP is one network, the same in every process and run."""
FALLBACK = f"random-init:seed={FALLBACK_SEED}"


@cache
def _file_hash(path: str, size: int, mtime_ns: int) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()[:16]


def _file_identity(path: str) -> str:
    resolved = Path(path).resolve()
    st = resolved.stat()
    return f"file:{resolved}#sha256={_file_hash(str(resolved), st.st_size, st.st_mtime_ns)}"


def _weights_file(weights: str | None) -> str | None:
    """The weights file in use: ``weights``, else ``GPAYN_CLIP_WEIGHTS``, else None; a named file must exist."""
    path = weights or os.environ.get("GPAYN_CLIP_WEIGHTS")
    if path and not Path(path).is_file():
        raise FileNotFoundError(f"CLIP weights file not found: {path}")
    return path or None


def clip_identity(weights: str | None = None) -> str:
    """The ``source`` a ``ClipEncoder(weights)`` built here would have, without building it (a file is hashed)."""
    path = _weights_file(weights)
    if path:
        return _file_identity(path)
    return "pretrained:openai" if _hub_reachable() else FALLBACK


def _load_model(weights: str | None) -> tuple[torch.nn.Module, str]:
    import open_clip

    path = _weights_file(weights)
    if path:
        model = open_clip.create_model(ARCH, pretrained=str(path))
        return model, _file_identity(path)
    if _hub_reachable():
        try:
            model = open_clip.create_model(ARCH, pretrained="openai")
            return model, "pretrained:openai"
        except Exception as exc:  # noqa: BLE001 - any download failure means offline
            log.debug("open_clip download failed: %s", exc)
    log.warning("CLIP %s: no pretrained weights reachable (set GPAYN_CLIP_WEIGHTS to a local file); using a RANDOM "
                "initialisation of the same architecture (seed %d, the same in every process)", ARCH, FALLBACK_SEED)
    with torch.random.fork_rng(devices=[]):  # the caller's global RNG stream is left as it was
        torch.manual_seed(FALLBACK_SEED)
        model = open_clip.create_model(ARCH, pretrained=None)
    return model, FALLBACK


class ClipEncoder:
    """Frozen CLIP image tower; ``encode`` maps (N, H, W, 3) uint8 images to (N, 512) float32 embeddings."""

    def __init__(self, weights: str | None = None, device: str = "cpu") -> None:
        model, self.source = _load_model(weights)
        self.device = torch.device(device)
        self.model = model.eval().to(self.device)
        for p in self.model.parameters():
            p.requires_grad_(False)
        self.size = 224
        self._mean = torch.tensor(_MEAN, device=self.device).view(1, 3, 1, 1)
        self._std = torch.tensor(_STD, device=self.device).view(1, 3, 1, 1)
        log.info("CLIP %s weights: %s on %s", ARCH, self.source, self.device)

    def preprocess(self, images: np.ndarray) -> torch.Tensor:
        """CLIP's transform on a batch: bicubic resize of the short side to 224, centre crop, normalise."""
        x = torch.from_numpy(np.ascontiguousarray(images)).to(self.device).permute(0, 3, 1, 2).float() / 255.0
        h, w = x.shape[-2:]
        scale = self.size / min(h, w)
        x = F.interpolate(x, size=(round(h * scale), round(w * scale)), mode="bicubic", align_corners=False,
                          antialias=True)
        h, w = x.shape[-2:]
        top, left = (h - self.size) // 2, (w - self.size) // 2
        x = x[..., top:top + self.size, left:left + self.size].clamp(0.0, 1.0)
        return (x - self._mean) / self._std

    @torch.no_grad()
    def encode(self, images: np.ndarray) -> np.ndarray:
        if images.ndim == 3:
            images = images[None]
        return self.model.encode_image(self.preprocess(images)).float().cpu().numpy()
