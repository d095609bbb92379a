"""``python -m gpayn_data.visualize REPO_ID [--root DIR] [--out DIR] [--episode K]``: an HTML report of a dataset.

One self-contained ``report.html`` (every chart inlined as base64 PNG, also saved next to it as a file) to judge a
collection at a glance: overview and versions, success by object x generator (bar chart + table), episode lengths
(success vs failure), per-step reward curves, end-effector height with the true object height (when the dataset
stores ``complementary_info.object_z``) and cumulative reward for a few labelled episodes, a strip of 8 head-camera
frames of episode ``K`` (when images are stored) and the failure causes.

``--root`` is the dataset directory itself (as for ``gpayn_data.collect``; default ``default_root(REPO_ID)``).
``--out`` defaults to ``outputs/<REPO_ID>/report`` relative to the working directory (``outputs/`` is git-ignored),
never inside the dataset, so a report is not pushed or aggregated with the data. ``--episode`` (default 0) picks
the camera-strip episode and is always among the plotted curves. Exit status 2 (one line on stderr) on bad input.
Only metadata and the few plotted episodes are read; videos are decoded with PyAV (``decode_video_frames``).
"""

from __future__ import annotations

import argparse
import base64
import io
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from envs.errors import GpaynError, cli_main
from gpayn_data import features as F
from gpayn_data import report_html as H
from gpayn_data.inspect import info as dataset_info
from gpayn_data.metadata import DatasetError, episodes

EE_Z = F.STATE_INDEX["cartesian.z"]
"""Index of ``cartesian.z`` (end-effector height) in ``observation.state``."""
STRIP_FRAMES = 8
MAX_CURVES = 6
SUCCESS_COLOR, FAILURE_COLOR = "#2a9d4b", "#d1495b"


def _png(fig: Any) -> bytes:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
    return buf.getvalue()


def _figure(w: float, h: float) -> Any:
    from matplotlib.figure import Figure

    return Figure(figsize=(w, h), layout="constrained")


def _label(row: pd.Series) -> str:
    outcome = "success" if bool(row["success"]) else f"failed: {row['cause']}"
    return f"ep {int(row['episode_index'])} ({outcome}, {int(row['length'])} steps)"


def pick_episodes(table: pd.DataFrame, k: int, n: int = MAX_CURVES) -> list[int]:
    """``k`` plus up to ``n - 1`` others, alternating failures and successes so both outcomes are shown."""
    fails = [int(i) for i in table.loc[~table["success"].astype(bool), "episode_index"] if i != k]
    wins = [int(i) for i in table.loc[table["success"].astype(bool), "episode_index"] if i != k]
    picked = [k]
    while len(picked) < n and (fails or wins):
        for pool in (fails, wins):
            if pool and len(picked) < n:
                picked.append(pool.pop(0))
    return sorted(picked)


def load_curves(root: Path, ids: list[int]) -> dict[int, pd.DataFrame]:
    """Per episode: ``step``, ``reward``, ``return`` (cumulative), ``ee_z`` and ``object_z`` (NaN if not stored)."""
    import pyarrow.parquet as pq

    files = sorted((root / "data").glob("chunk-*/file-*.parquet"))
    parts = []
    for f in files:
        names = set(pq.ParquetFile(f).schema_arrow.names)
        cols = ["episode_index", "frame_index", F.REWARD, F.STATE] + ([F.OBJECT_Z] if F.OBJECT_Z in names else [])
        parts.append(pq.read_table(f, columns=cols, filters=[("episode_index", "in", ids)]).to_pandas())
    df = pd.concat(parts) if parts else pd.DataFrame()
    out = {}
    for k, g in df.groupby("episode_index"):
        g = g.sort_values("frame_index")
        reward = np.asarray([np.ravel(x)[0] for x in g[F.REWARD]], dtype=float)
        obj_z = (np.asarray([np.ravel(x)[0] for x in g[F.OBJECT_Z]], dtype=float) if F.OBJECT_Z in g
                 else np.full(len(g), np.nan))
        out[int(k)] = pd.DataFrame({"step": g["frame_index"].to_numpy(), "reward": reward,
                                    "return": np.cumsum(reward), "ee_z": np.stack(g[F.STATE].to_numpy())[:, EE_Z],
                                    "object_z": obj_z})
    return out


def plot_success(groups: list[dict]) -> bytes:
    """Stacked successes/failures per group (counts, so a 0% group still shows its episodes), rate on top."""
    fig = _figure(max(4.0, 1.6 * len(groups) + 2), 3.6)
    ax = fig.subplots()
    labels = [f"{g['object']}\n{g['generator']}" for g in groups]
    ok = np.array([g["successes"] for g in groups])
    total = np.array([g["episodes"] for g in groups])
    ax.bar(labels, ok, color=SUCCESS_COLOR, width=0.6, label="success")
    ax.bar(labels, total - ok, bottom=ok, color=FAILURE_COLOR, width=0.6, label="failure")
    for x, g in enumerate(groups):
        ax.annotate(f"{g['success_rate']:.0%} ({g['successes']}/{g['episodes']})", (x, g["episodes"]),
                    ha="center", va="bottom", xytext=(0, 2), textcoords="offset points")
    ax.set_ylim(0, max(total) * 1.15)
    ax.set_ylabel("episodes")
    ax.set_title("success by object x grasp generator (label: success rate)")
    ax.legend(loc="lower right", fontsize=8)
    return _png(fig)


def plot_lengths(table: pd.DataFrame) -> bytes:
    ok = table["success"].astype(bool)
    lengths = table["length"].astype(int)
    fig = _figure(7, 3.6)
    ax = fig.subplots()
    bins = np.histogram_bin_edges(lengths, bins=min(30, max(5, len(lengths))))
    ax.hist([lengths[ok], lengths[~ok]], bins=bins, stacked=True, color=[SUCCESS_COLOR, FAILURE_COLOR],
            label=[f"success ({int(ok.sum())})", f"failure ({int((~ok).sum())})"])
    ax.set_xlabel("episode length [steps]")
    ax.set_ylabel("episodes")
    ax.set_title("episode length histogram")
    ax.legend()
    return _png(fig)


def _colors(ids: list[int]) -> dict[int, Any]:
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    return {k: cmap(i % 10) for i, k in enumerate(ids)}


def plot_rewards(curves: dict[int, pd.DataFrame], table: pd.DataFrame, fps: float) -> bytes:
    fig = _figure(9, 3.8)
    ax = fig.subplots()
    colors = _colors(list(curves))
    for k, c in curves.items():
        ax.plot(c["step"], c["reward"], color=colors[k], lw=1, label=_label(table.iloc[k]))
    ax.set_xlabel(f"step ({fps:g} steps/s)")
    ax.set_ylabel("next.reward")
    ax.set_title("per-step reward")
    ax.legend(fontsize=8)
    return _png(fig)


def plot_heights(curves: dict[int, pd.DataFrame], table: pd.DataFrame) -> bytes:
    from matplotlib.lines import Line2D

    fig = _figure(9, 6.4)
    ax_z, ax_r = fig.subplots(2, 1, sharex=True)
    colors = _colors(list(curves))
    has_obj = any(np.isfinite(c["object_z"]).any() for c in curves.values())
    for k, c in curves.items():
        ax_z.plot(c["step"], c["ee_z"], color=colors[k], lw=1.2)
        if has_obj:
            ax_z.plot(c["step"], c["object_z"], color=colors[k], lw=1.2, ls="--")
        ax_r.plot(c["step"], c["return"], color=colors[k], lw=1.2, label=_label(table.iloc[k]))
    style = [Line2D([], [], color="k", lw=1.2, label="end-effector z (cartesian.z)")]
    if has_obj:
        style.append(Line2D([], [], color="k", lw=1.2, ls="--", label=f"object z ({F.OBJECT_Z})"))
    ax_z.legend(handles=style, fontsize=8, loc="upper left")
    ax_z.set_ylabel("height [m]")
    ax_z.set_title("end-effector" + (" and object" if has_obj else "") + " height")
    ax_r.set_ylabel("cumulative reward")
    ax_r.set_xlabel("step")
    ax_r.set_title("cumulative reward (return so far)")
    ax_r.legend(fontsize=8)
    return _png(fig)


def camera_frames(repo_id: str, root: Path, k: int, n: int = STRIP_FRAMES) -> list[tuple[int, np.ndarray]]:
    """``n`` evenly spaced head-camera frames of episode ``k`` as (frame index, HxWx3 uint8)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
    from lerobot.datasets.video_utils import decode_video_frames

    meta = LeRobotDatasetMetadata(repo_id, root=root)
    ep = meta.episodes[k]
    path = root / meta.get_video_file_path(k, F.IMAGE)
    start = float(ep[f"videos/{F.IMAGE}/from_timestamp"])
    idx = sorted({int(i) for i in np.linspace(0, int(ep["length"]) - 1, n).round()})
    out = []
    for i in idx:
        with warnings.catch_warnings():  # torchvision's video deprecation notice; PyAV is what works here
            warnings.simplefilter("ignore", UserWarning)
            frame = decode_video_frames(path, [start + i / meta.fps], 0.5 / meta.fps, backend="pyav")[0]
        out.append((i, (frame.permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)))
    return out


def plot_strip(frames: list[tuple[int, np.ndarray]], label: str, fps: float) -> bytes:
    cols = 4
    rows = (len(frames) + cols - 1) // cols
    h, w = frames[0][1].shape[:2]
    fig = _figure(16, 16 / cols * h / w * rows + 0.6)
    axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    for ax in axes:
        ax.axis("off")
    for ax, (i, img) in zip(axes, frames, strict=False):
        ax.imshow(img)
        ax.set_title(f"frame {i} (t = {i / fps:.2f} s)", fontsize=10)
    fig.suptitle(f"head camera ({F.IMAGE}), {label}")
    return _png(fig)


def _overview(d: dict) -> str:
    v = d["versions"]
    rate = "-" if d["success_rate"] is None else f"{d['success_rate']:.2f}"
    rows = [("repo id", d["repo_id"]), ("root", d["root"]), ("episodes", d["episodes"]), ("frames", d["frames"]),
            ("fps", d["fps"]), ("success", f"{d['successes']}/{d['episodes']} ({rate})"),
            ("size on disk", f"{d['size_mb']:.2f} MB"), ("LeRobot codebase_version", v["codebase_version"]),
            ("gpayn format_version", v["format_version"]), ("gpayn code_version", v["code_version"]),
            ("collection runs", v["collection_runs"]), ("hub revision", v["hub_revision"] or "-")]
    feats = H.table(["feature", "dtype", "shape"], [(f["name"], f["dtype"], tuple(f["shape"])) for f in d["features"]])
    return H.section("overview", "Overview", H.table(["", "value"], rows), feats)


def _causes(table: pd.DataFrame) -> str:
    failed = table[~table["success"].astype(bool)]
    if failed.empty:
        return H.section("failure-causes", "Failure causes", H.note("no failed episodes"))
    rows = []
    for cause, g in sorted(failed.groupby("cause"), key=lambda kv: -len(kv[1])):
        by = g.groupby(["object", "grasp_generator"]).size()
        ids = [int(i) for i in g["episode_index"]]
        rows.append((cause, len(g), f"{len(g) / len(failed):.2f}", f"{len(g) / len(table):.2f}",
                     ", ".join(f"{o} / {gen}: {n}" for (o, gen), n in by.items()),
                     ", ".join(map(str, ids[:20])) + (" ..." if len(ids) > 20 else "")))
    return H.section("failure-causes", "Failure causes",
                     H.table(["cause", "episodes", "share of failures", "share of all", "object / generator",
                              "episode indices"], rows))


def demo_videos(path: Path, table: pd.DataFrame, out_dir: Path, stride: int) -> str:
    """One successful and one failed episode per object x generator, rendered by replay (``render.py``) into
    ``out_dir/videos/`` and inlined into the report as base64 MP4."""
    from gpayn_data.render import render_episode

    parts = []
    for (obj, gen), g in table.groupby(["object", "grasp_generator"], sort=True):
        for label, rows in (("success", g[g["success"].astype(bool)]), ("failure", g[~g["success"].astype(bool)])):
            if rows.empty:
                parts.append(H.note(f"{obj} / {gen}: no {label} to show"))
                continue
            k = int(rows["episode_index"].iloc[0])
            mp4 = render_episode(path, k, out_dir / "videos" / f"episode_{k:06d}.mp4", "close", stride)
            data = base64.b64encode(mp4.read_bytes()).decode("ascii")
            caption = (f"{obj} / {gen}: episode {k}, {label} ({rows['cause'].iloc[0]}), "
                       f"{int(rows['length'].iloc[0])} steps (every {stride}th step)")
            parts.append(f'<figure><video controls muted width="480" src="data:video/mp4;base64,{data}"></video>'
                         f"<figcaption>{H.esc(caption)}</figcaption></figure>")
    return H.section("videos", "Demonstrations (replayed)", *parts)


def report(repo_id: str, root: str | Path | None = None, out: str | Path | None = None, episode: int = 0,
           videos: bool = True, video_stride: int = 8) -> Path:
    """Write ``report.html`` and the PNGs (and, with ``videos``, the MP4s) into ``out``; returns the HTML path.
    Raises ``DatasetError``."""
    d = dataset_info(repo_id, root)
    path = Path(d["root"])
    table = episodes(repo_id, path).sort_values("episode_index").reset_index(drop=True)
    n = len(table)
    if n == 0:
        raise DatasetError(f"{path} has no episodes")
    if not 0 <= episode < n:
        raise DatasetError(f"--episode {episode} is out of range: {repo_id} has {n} episodes (valid 0..{n - 1})")
    out_dir = Path(out) if out is not None else Path("outputs") / repo_id / "report"
    out_dir.mkdir(parents=True, exist_ok=True)
    fps = float(d["fps"] or 1)
    pngs: dict[str, bytes] = {}

    pngs["success_by_group.png"] = plot_success(d["groups"])
    groups = H.table(["object", "generator", "episodes", "successes", "success rate", "mean length"],
                     [(g["object"], g["generator"], g["episodes"], g["successes"], f"{g['success_rate']:.2f}",
                       f"{g['mean_length']:.0f}") for g in d["groups"]])
    sections = [_overview(d),
                H.section("success", "Success by object x generator",
                          H.figure(pngs["success_by_group.png"], "success rate by object x generator"), groups)]

    pngs["episode_lengths.png"] = plot_lengths(table)
    sections.append(H.section("lengths", "Episode lengths", H.figure(pngs["episode_lengths.png"],
                                                                     "episode length histogram")))

    ids = pick_episodes(table, episode)
    curves = load_curves(path, ids)
    pngs["reward_curves.png"] = plot_rewards(curves, table, fps)
    pngs["height_and_return.png"] = plot_heights(curves, table)
    has_obj = any(np.isfinite(c["object_z"]).any() for c in curves.values())
    sections.append(H.section(
        "curves", "Episode curves",
        H.note(f"episodes {', '.join(map(str, ids))} (episode {episode} plus failures and successes)"),
        H.figure(pngs["reward_curves.png"], "per-step reward", "next.reward of each step"),
        H.figure(pngs["height_and_return.png"], "heights and cumulative reward",
                 "top: end-effector z (solid)" + (f", object z from {F.OBJECT_Z} (dashed)" if has_obj else
                                                  "; this dataset does not store the object height") +
                 "; bottom: cumulative reward")))

    if F.IMAGE in {f["name"] for f in d["features"]}:
        name = f"camera_episode_{episode}.png"
        frames = camera_frames(repo_id, path, episode)
        pngs[name] = plot_strip(frames, _label(table.iloc[episode]), fps)
        cam = H.figure(pngs[name], f"head camera frames of episode {episode}",
                       f"{len(frames)} evenly spaced frames of episode {episode}")
    else:
        cam = H.note("no camera images stored in this dataset (collected without --images)")
    sections.append(H.section("camera", f"Head camera, episode {episode}", cam))
    if videos:
        sections.append(demo_videos(path, table, out_dir, video_stride))
    sections.append(_causes(table))

    for fname, data in pngs.items():
        (out_dir / fname).write_bytes(data)
    html_path = out_dir / "report.html"
    html_path.write_text(H.page(f"gpayn dataset report: {repo_id}", *sections))
    return html_path


@cli_main(usage=(OSError,))
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gpayn_data.visualize", description=__doc__.splitlines()[0])
    ap.add_argument("repo_id", help="dataset repo id, e.g. local/icub_sugar")
    ap.add_argument("--root", type=Path, default=None, help="dataset directory (default datasets/<repo_id>)")
    ap.add_argument("--out", type=Path, default=None, help="report directory (default outputs/<repo_id>/report)")
    ap.add_argument("--episode", type=int, default=0, help="episode for the camera strip (default 0)")
    ap.add_argument("--no-videos", action="store_true",
                    help="skip the replayed videos of one success and one failure per object x generator")
    ap.add_argument("--video-stride", type=int, default=8, help="render every N-th step in the videos (default 8)")
    a = ap.parse_args(argv)
    if a.video_stride < 1:
        raise GpaynError(f"--video-stride must be >= 1, got {a.video_stride}")
    path = report(a.repo_id, a.root, a.out, a.episode, videos=not a.no_videos, video_stride=a.video_stride)
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
