"""LeRobot's metadata writes made atomic: a full disk or a kill mid-write never leaves half a file.

Its own module so that the spool's repair and the writer share it without the spool importing the writer (imports
go one way: collect -> parallel -> writer -> spool).
"""

from __future__ import annotations

import functools
from pathlib import Path

from envs.errors import writing


def _atomic(write):  # noqa: ANN001, ANN202 - LeRobot's writer of one file: (data, path) -> None
    """``write`` into a temporary file renamed over the target (removed if the write fails)."""

    @functools.wraps(write)
    def atomic(data, path) -> None:  # noqa: ANN001
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.tmp")
        try:
            with writing(path):
                write(data, tmp)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        tmp.replace(path)

    atomic.gpayn_atomic = True
    return atomic


def make_lerobot_metadata_atomic() -> None:
    """LeRobot 0.4.4 rewrites ``meta/info.json``, ``meta/stats.json`` (``write_json``) and ``meta/tasks.parquet``
    in place at every episode: a full disk or a kill in the middle would leave half a file, which makes the whole
    dataset unreadable (``gpayn_data.integrity`` refuses it, no repair can rebuild it). Replaced, once per process,
    by the same writes into a temporary file renamed into place."""
    from lerobot.datasets import lerobot_dataset as lrd
    from lerobot.datasets import utils

    if getattr(utils.write_json, "gpayn_atomic", False):
        return
    utils.write_json = lrd.write_json = _atomic(utils.write_json)

    def write_tasks(tasks, local_dir: Path) -> None:  # noqa: ANN001 - a DataFrame
        _atomic(lambda t, path: t.to_parquet(path))(tasks, Path(local_dir) / utils.DEFAULT_TASKS_PATH)

    lrd.write_tasks = write_tasks
