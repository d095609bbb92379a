"""``python -m gpayn_data.inspect REPO_ID [--root DIR]``: what a gpayn dataset holds, without loading its frames.

Reads only metadata (``meta/info.json``, the per-episode table, ``meta/gpayn_collection.json``), so it is fast on any
dataset size: episodes, frames, success rate by object x generator, failure causes, the feature schema, the versions
that produced it (LeRobot codebase, gpayn format and code, collection runs, hub revision when it was pulled from the
local hub) and its size on disk. ``--root`` is the dataset directory itself, as for ``gpayn_data.collect``; without
it the dataset is looked up at ``default_root(REPO_ID)``. Exit status 2 (one line on stderr) when there is no gpayn
dataset there, or when it is damaged (``gpayn_data.integrity``); ``--verify`` lists every problem of the dataset.
"""

from __future__ import annotations

import argparse
import io
import json
import sys
from collections import Counter
from pathlib import Path
from typing import Any

from envs.errors import cli_main
from gpayn_data.hub import REVISION_FILE as HUB_REVISION_FILE
from gpayn_data.integrity import require_intact, verify
from gpayn_data.metadata import DatasetError, default_root, episodes, read_collection


def resolve_root(repo_id: str, root: str | Path | None) -> Path:
    """The dataset directory, checked to be a LeRobot dataset (``meta/info.json``)."""
    path = Path(root) if root is not None else default_root(repo_id)
    if not path.exists():
        how = "--root" if root is not None else f"default root for {repo_id!r}"
        raise DatasetError(f"no dataset at {path} ({how} does not exist)")
    if not (path / "meta/info.json").is_file():
        raise DatasetError(f"{path} is not a LeRobot dataset (meta/info.json missing)")
    return path


def _read_info(root: Path) -> dict:
    try:
        info = json.loads((root / "meta/info.json").read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise DatasetError(f"{root}/meta/info.json is unreadable: {exc}") from exc
    if not isinstance(info, dict) or "features" not in info or "total_episodes" not in info:
        raise DatasetError(f"{root}/meta/info.json is not LeRobot dataset metadata")
    return info


def _hub_revision(root: Path) -> str | None:
    """``repo@revision`` that ``gpayn_data.hub pull`` recorded at the dataset root (None: not pulled from a hub)."""
    path = root / HUB_REVISION_FILE
    if not path.is_file():
        return None
    text = path.read_text().strip()
    try:
        data = json.loads(text)
    except json.JSONDecodeError:
        return text.splitlines()[0] if text else None
    if isinstance(data, dict):
        return f"{data['repo_id']}@{data['revision']}" if "repo_id" in data else str(data.get("revision", text))
    return str(data)


def _size_mb(root: Path) -> float:
    return sum(p.stat().st_size for p in root.rglob("*") if p.is_file()) / 1e6


def info(repo_id: str, root: str | Path | None = None) -> dict[str, Any]:
    """Everything ``inspect`` reports, as plain data (JSON-serialisable); raises ``DatasetError`` on bad input."""
    path = resolve_root(repo_id, root)
    require_intact(path)  # before anything reads it: a damaged file gets one line naming it
    meta = _read_info(path)
    try:
        table = episodes(repo_id, path)
    except (KeyError, ValueError, OSError) as exc:
        raise DatasetError(f"{path} is a LeRobot dataset but not a gpayn one (no episode table: {exc})") from exc
    rows = table.to_dict("records")
    groups = []
    for (obj, gen), g in table.groupby(["object", "grasp_generator"], sort=True):
        ok = int(g["success"].astype(bool).sum())
        fails = Counter(str(c) for c, s in zip(g["cause"], g["success"], strict=True) if not bool(s))
        groups.append({"object": str(obj), "generator": str(gen), "episodes": len(g), "successes": ok,
                       "success_rate": ok / len(g), "mean_length": float(g["length"].mean()),
                       "causes": dict(sorted(fails.items()))})
    successes = sum(bool(r["success"]) for r in rows)
    collection = read_collection(path) or {}
    gpayn_mirror = meta.get("gpayn", {})
    runs = collection.get("runs", [])
    return {
        "repo_id": repo_id,
        "root": str(path),
        "episodes": int(meta["total_episodes"]),
        "frames": int(meta["total_frames"]),
        "fps": meta.get("fps"),
        "robot_type": meta.get("robot_type"),
        "successes": successes,
        "success_rate": successes / len(rows) if rows else None,
        "groups": groups,
        "causes": dict(sorted(Counter(str(r["cause"]) for r in rows if not bool(r["success"])).items())),
        "features": [{"name": k, "dtype": v["dtype"], "shape": list(v["shape"])} for k, v in meta["features"].items()],
        "versions": {
            "codebase_version": meta.get("codebase_version"),
            "format_version": collection.get("format_version", gpayn_mirror.get("format_version")),
            "code_version": runs[-1]["code_version"] if runs else gpayn_mirror.get("code_version"),
            "collection_runs": len(runs) if runs else gpayn_mirror.get("runs"),
            "hub_revision": _hub_revision(path),
        },
        "size_mb": _size_mb(path),
    }


def _fmt(v: object) -> str:
    return "-" if v is None else str(v)


def summary_text(data: dict[str, Any], width: int = 110) -> str:
    """``info()`` rendered as rich tables, returned as plain text (no colour codes)."""
    from rich.console import Console
    from rich.table import Table

    buf = io.StringIO()
    con = Console(file=buf, width=width, color_system=None, force_terminal=False)
    rate = data["success_rate"]
    con.print(f"dataset {data['repo_id']} at {data['root']}")
    con.print(f"episodes: {data['episodes']}  frames: {data['frames']}  fps: {_fmt(data['fps'])}  "
              f"success: {data['successes']}/{data['episodes']}"
              + (f" ({rate:.2f})" if rate is not None else "") + f"  size: {data['size_mb']:.2f} MB")

    t = Table(title="success by object x generator")
    for col in ("object", "generator", "episodes", "successes", "success rate", "mean length", "failure causes"):
        t.add_column(col)
    for g in data["groups"]:
        t.add_row(g["object"], g["generator"], str(g["episodes"]), str(g["successes"]), f"{g['success_rate']:.2f}",
                  f"{g['mean_length']:.0f}", ", ".join(f"{k} {v}" for k, v in g["causes"].items()) or "-")
    con.print(t)

    t = Table(title="features")
    for col in ("name", "dtype", "shape"):
        t.add_column(col)
    for f in data["features"]:
        t.add_row(f["name"], f["dtype"], str(tuple(f["shape"])))
    con.print(t)

    v = data["versions"]
    t = Table(title="versions")
    t.add_column("what")
    t.add_column("value")
    t.add_row("LeRobot codebase_version", _fmt(v["codebase_version"]))
    t.add_row("gpayn format_version", _fmt(v["format_version"]))
    t.add_row("gpayn code_version", _fmt(v["code_version"]))
    t.add_row("collection runs", _fmt(v["collection_runs"]))
    t.add_row("hub revision", _fmt(v["hub_revision"]))
    con.print(t)
    return buf.getvalue()


@cli_main(usage=(OSError,))
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gpayn_data.inspect", description=__doc__.splitlines()[0])
    ap.add_argument("repo_id", help="dataset repo id, e.g. local/icub_sugar")
    ap.add_argument("--root", type=Path, default=None, help="dataset directory (default datasets/<repo_id>)")
    ap.add_argument("--json", action="store_true", help="print the info as JSON instead of tables")
    ap.add_argument("--verify", action="store_true",
                    help="check every file and count of the dataset and list every problem (exit 2 if any)")
    a = ap.parse_args(argv)
    if a.verify:
        report = verify(resolve_root(a.repo_id, a.root))
        print("\n".join(report.lines()))
        if not report.ok:
            n = len(report.problems)
            raise DatasetError(f"{report.root} is damaged: {n} problem{'s' if n > 1 else ''}, listed above")
        return 0
    data = info(a.repo_id, a.root)
    print(json.dumps(data, indent=2) if a.json else summary_text(data), end="" if not a.json else "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
