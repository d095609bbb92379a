"""Videos of evaluation episodes: the first success and the first failure, rendered afterwards by exact replay.

Evaluation records each episode's states and actions (cheap); ``gpayn_data.render`` then re-simulates the chosen
episodes in this process and writes annotated MP4s, verifying every step against the recorded states. Rendering
costs ~0.15 s per frame on a CPU-only machine, so training renders only where asked (``eval_videos``).
"""

from __future__ import annotations

from pathlib import Path

from gpayn_policies.evaluation import EvalResult


def evaluation_videos(result: EvalResult, object_name: str, generator: str, max_episode_steps: int, out: Path,
                      stride: int = 4, rotation: bool = True, object_mass: float | None = None) -> dict[str, Path]:
    """MP4s of the first successful and the first failed episode of ``result`` (recorded with ``record=True``);
    returns {"success": path, "failure": path} for those that exist."""
    from gpayn_data.metadata import code_version
    from gpayn_data.render import StoredEpisode, write_video

    written: dict[str, Path] = {}
    for kind, wanted in (("success", True), ("failure", False)):
        first = next((o for o in result.outcomes if o["success"] == wanted and o["seed"] in result.trajectories),
                     None)
        if first is None:
            continue
        track = result.trajectories[first["seed"]]
        ep = StoredEpisode(index=first["seed"], seed=first["seed"], object=object_name, generator=generator,
                           states=track["states"], actions=track["actions"], rewards=track["rewards"],
                           cause=first["cause"], success=wanted, max_episode_steps=max_episode_steps,
                           recorded_with=code_version(), label=f"evaluation episode (seed {first['seed']})",
                           rotation=rotation, object_mass=object_mass)
        written[kind] = write_video(ep, out / f"{kind}_seed{first['seed']}.mp4", "close", stride)
    return written
