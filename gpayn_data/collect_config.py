"""``CollectConfig``: what one ``collect`` run records (shared by the CLI and its worker processes)."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from envs.errors import GpaynError, InvalidChoiceError

REPO_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*/[A-Za-z0-9][A-Za-z0-9._-]*$")
MASS_TAG = "#mass="
"""A mesh-file object is stored as ``<absolute path>#mass=<kg>``: the mass is part of what the dataset is, and the
one string reaches every worker process and every resume unchanged."""


def mesh_ref(path: str, mass: float) -> str:
    return f"{Path(path).resolve()}{MASS_TAG}{mass:g}"


def split_object_ref(ref: str) -> tuple[str, float | None]:
    """``(object name or mesh path, mass [kg] or None)`` of an entry of ``CollectConfig.objects``."""
    if MASS_TAG in ref:
        path, mass = ref.rsplit(MASS_TAG, 1)
        return path, float(mass)
    return ref, None


@dataclass
class CollectConfig:
    repo_id: str
    root: Path | None = None
    """Dataset directory itself (LeRobot convention); default ``datasets/<repo_id>`` or ``$HF_LEROBOT_HOME``."""
    objects: list[str] = field(default_factory=lambda: ["004_sugar_box"])
    """Object names (proxies, real meshes such as ``004_sugar_box_mesh``) or mesh files (stored as ``mesh_ref``)."""
    object_mass: float | None = None
    """Mass [kg] of the mesh-file objects in ``objects`` (``--object-mass``); folded into their entries."""
    generator: str = "superquadric"
    episodes: int = 20
    """Target number of episodes in the dataset."""
    seed: int = 0
    workers: int = 1
    images: bool = False
    """Store the 480x640 head-camera RGB as a video feature (renders every step)."""
    clip: bool = False
    """Store the 512-d CLIP embedding of the head camera per frame (renders + encodes every step)."""
    resume: bool = False
    repair: bool = False
    """On resume, also repair damage a hard kill does not explain (``--repair``): keep the intact episodes, drop the
    rest (recorded again). Without it such a dataset is refused, with what the repair would drop."""
    checkpoint_every: int = 20
    """Episodes between finalizations (bounds what a hard kill can lose)."""
    max_episode_steps: int = 2000
    """Episode cap (the paper's 2000); a lower cap truncates the scripted demos (small test datasets)."""

    def __post_init__(self) -> None:
        from envs.grasping import available_generators
        from envs.mesh_import import is_mesh_path
        from envs.objects import PROXIES, check_object
        from gpayn_data.metadata import default_root

        if not REPO_ID_RE.match(self.repo_id):
            raise GpaynError(f"bad repo id {self.repo_id!r}: expected 'namespace/name' (letters, digits, . _ -)")
        refs = []
        for obj in self.objects:
            ref, mass = split_object_ref(obj)
            is_mesh = ref not in PROXIES and is_mesh_path(ref)
            mass = mass if mass is not None else (self.object_mass if is_mesh else None)
            check_object(ref, mass)
            refs.append(mesh_ref(ref, mass) if is_mesh else ref)  # type: ignore[arg-type]
        if self.object_mass is not None and refs == self.objects:
            raise GpaynError("--object-mass applies to mesh files only; none of the objects is one")
        self.objects, self.object_mass = refs, None
        if self.generator not in available_generators():
            raise InvalidChoiceError("grasp generator", self.generator, available_generators())
        if self.episodes < 1:
            raise GpaynError(f"--episodes must be >= 1, got {self.episodes}")
        if self.max_episode_steps < 1:
            raise GpaynError(f"--max-episode-steps must be >= 1, got {self.max_episode_steps}")
        if self.workers < 1:
            raise GpaynError(f"--workers must be >= 1, got {self.workers}")
        self.root = Path(self.root) if self.root is not None else default_root(self.repo_id)

    def dataset_config(self) -> dict:
        """What defines the dataset's content (must match on resume)."""
        out = {"objects": self.objects, "generator": self.generator, "seed": self.seed, "images": self.images,
               "clip": self.clip}
        if self.max_episode_steps != 2000:
            out["max_episode_steps"] = self.max_episode_steps
        return out

    def seed_of(self, k: int) -> int:
        return self.seed + k

    def object_of(self, k: int) -> str:
        return self.objects[k % len(self.objects)]
