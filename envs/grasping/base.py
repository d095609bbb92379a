"""The grasp-generator interface: ``propose(scene) -> GraspProposal``, and a registry of generators by name."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import mujoco
import numpy as np

from envs.errors import GpaynError, InvalidChoiceError
from envs.ik import ArmIK, IKResult
from envs.objects import ObjectSpec

PREGRASP_DISTANCE = 0.05
"""The hand starts this far [m] back from the grasp pose along the approach line."""


class NoGraspFound(GpaynError):
    """The generator found no reachable grasp for this scene."""


@dataclass(frozen=True)
class GraspProposal:
    """A target pose of ``r_hand_dh_frame`` (world frame) and the quantities derived from it.

    ``approach`` is the unit vector from the object centre through the grasp point (u in the spec); the pre-grasp
    pose is the grasp pose moved ``PREGRASP_DISTANCE`` along it.
    """

    position: np.ndarray
    rotation: np.ndarray
    object_center: np.ndarray
    score: float
    generator: str
    elapsed_s: float = 0.0
    extras: dict = field(default_factory=dict)

    @property
    def approach(self) -> np.ndarray:
        u = self.position - self.object_center
        n = np.linalg.norm(u)
        # A grasp at the centre itself: back off along the palm normal instead.
        return u / n if n > 1e-6 else -self.rotation[:, 2]

    def pregrasp_position(self, distance: float = PREGRASP_DISTANCE) -> np.ndarray:
        return self.position + distance * self.approach


@dataclass
class GraspScene:
    """What a generator may look at: the simulation (for rendering), the object's registry entry, and the IK."""

    model: mujoco.MjModel
    data: mujoco.MjData
    object: ObjectSpec
    ik: ArmIK
    arm_qpos: np.ndarray
    rng: np.random.Generator
    render_depth: Callable[[], tuple[np.ndarray, np.ndarray]] | None = None
    """Returns (depth [m] HxW, object mask HxW) from the head camera; None when rendering is unavailable."""
    reset_solutions: dict[tuple[bytes, bytes, bytes], IKResult] = field(default_factory=dict, repr=False)
    """``reset_ik`` results by (start, position, rotation)."""

    def reset_ik(self, position: np.ndarray, rotation: np.ndarray) -> IKResult:
        """``ik.solve_reset(position, rotation)`` from ``arm_qpos``, leaving the IK warm start at the result (as
        ``solve_reset`` does). Memoised: the solve is deterministic, so the env's reset IK to the chosen 10 cm
        pre-grasp, the very solve the generator's reachability check of that pose ran, reuses its result."""
        pos = np.asarray(position, dtype=np.float64)
        rot = np.asarray(rotation, dtype=np.float64)
        key = (np.asarray(self.arm_qpos, dtype=np.float64).tobytes(), pos.tobytes(), rot.tobytes())
        result = self.reset_solutions.get(key)
        if result is None:
            self.ik.set_qpos(self.arm_qpos)
            result = self.reset_solutions[key] = self.ik.solve_reset(pos, rot)
        else:
            self.ik.set_qpos(result.qpos)  # where the solve left the warm start
        return result


class GraspGenerator(Protocol):
    name: str

    def propose(self, scene: GraspScene) -> GraspProposal: ...


_REGISTRY: dict[str, Callable[[], GraspGenerator]] = {}


def register_generator(name: str, factory: Callable[[], GraspGenerator]) -> None:
    _REGISTRY[name] = factory


def make_generator(name: str) -> GraspGenerator:
    """Instantiate a registered generator (raises ``InvalidChoiceError`` naming the valid ones)."""
    if name not in _REGISTRY:
        raise InvalidChoiceError("grasp generator", name, _REGISTRY)
    return _REGISTRY[name]()


def available_generators() -> tuple[str, ...]:
    return tuple(sorted(_REGISTRY))


def is_reachable(scene: GraspScene, position: np.ndarray, rotation: np.ndarray) -> bool:
    """Reset-mode IK check of a pose from the current arm configuration (restores the IK warm start after)."""
    saved = scene.ik.qpos
    result = scene.reset_ik(position, rotation)
    scene.ik.set_qpos(saved)
    return result.success and result.orientation_error < np.deg2rad(30)


PREGRASP_CHECK_DISTANCE = 0.10
"""The env's reset IK targets the pre-grasp this far out [m]; a candidate needs it and the grasp reachable."""


def first_reachable(scene: GraspScene, candidates: list, center: np.ndarray, generator: str):  # noqa: ANN201
    """The best-scored candidate (objects with ``position``, ``rotation``, ``score``) whose 10 cm pre-grasp and
    grasp poses both pass the IK check, with the number checked; (None, n) when none does."""
    for checked, cand in enumerate(candidates, start=1):
        proposal = GraspProposal(position=cand.position, rotation=cand.rotation, object_center=center,
                                 score=cand.score, generator=generator)
        if (is_reachable(scene, proposal.pregrasp_position(PREGRASP_CHECK_DISTANCE), cand.rotation)
                and is_reachable(scene, cand.position, cand.rotation)):
            return cand, checked
    return None, len(candidates)


class Timer:
    def __enter__(self) -> Timer:
        self.start = time.perf_counter()
        return self

    def __exit__(self, *exc: object) -> None:
        self.elapsed = time.perf_counter() - self.start
