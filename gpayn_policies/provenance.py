"""Which software a run was trained with, so a result can be traced after a dependency moves.

MuJoCo went from 3.x to 4.x under ``mujoco>=3.3`` while this project's results were being made; the scripted pipeline
then solves one of the 20 evaluation states fewer. The card of every checkpoint records the versions of the
process that wrote it (``software:`` in its front matter), and an experiment's ``results.json`` lists the distinct
sets its runs used, so two results can be told apart by more than their date.
"""

from __future__ import annotations

import functools
import json
import platform
from importlib import metadata
from pathlib import Path

from gpayn_data.metadata import code_version

PACKAGES = ("mujoco", "mink", "torch", "numpy", "lerobot", "gymnasium")
FRONT_MATTER_KEY = "software"


def _cpu_model() -> str:
    """The CPU's model name: it decides the speed and whether ``matmul_precision: auto`` picks bf16."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.partition(":")[2].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def software_versions() -> dict[str, str]:
    """Python, the CPU and the versions of the packages that decide a run's numbers (simulator, IK, learner, data).

    The first call's answer holds for the process, so a run that calls it when it starts records the commit it
    loaded, not one made while it trained."""
    return dict(_first_versions())


@functools.cache
def _first_versions() -> dict[str, str]:
    found = {"python": platform.python_version(), "cpu": _cpu_model(), "gpayn": code_version()}  # with its commit
    for name in PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


def read_software(card: Path) -> dict[str, str] | None:
    """The ``software:`` entry of a card's front matter; None for cards written before it was recorded."""
    lines = card.read_text().splitlines()
    if not lines or lines[0] != "---":
        return None
    for line in lines[1:]:
        if line == "---":
            break
        key, _, value = line.partition(": ")
        if key == FRONT_MATTER_KEY:
            return json.loads(value)
    return None


def distinct(entries: list[dict[str, str] | None]) -> list[dict[str, str]]:
    """The different software sets among runs, in first-seen order (runs without a record are left out)."""
    seen: list[dict[str, str]] = []
    for e in entries:
        if e is not None and e not in seen:
            seen.append(e)
    return seen


def one_line(entry: dict[str, str]) -> str:
    """``python 3.11.7, cpu ..., mujoco 4.2.0, ...``: one software set as the cards and reports print it."""
    return ", ".join(f"{k} {v}" for k, v in entry.items())


def describe(entries: list[dict[str, str]], unrecorded: int = 0) -> str:
    """The software sets for the markdown reports, e.g. ``software: mujoco 4.2.0, torch 2.10.0, ...``;
    ``unrecorded`` runs (cards older than the record) are counted, so one set is not read as every run's."""
    if not entries:
        return "software: not recorded (runs made before gpayn recorded it)"
    lines = [one_line(e) for e in entries]
    head = "software" if len(lines) == 1 else f"software ({len(lines)} different sets among the runs)"
    tail = f" ({unrecorded} more runs made before gpayn recorded it)" if unrecorded else ""
    return f"{head}: " + "; ".join(lines) + tail
