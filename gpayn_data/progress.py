"""Console progress for long collections (episodes, success so far, frames/s, ETA) and the final summary table."""

from __future__ import annotations

import time
from collections import defaultdict
from pathlib import Path

from tqdm import tqdm


class Progress:
    def __init__(self, total: int, initial: int = 0, initial_success: int = 0) -> None:
        self.bar = tqdm(total=total, initial=initial, unit="ep", desc="collect", dynamic_ncols=True)
        self.done, self.success, self.frames = initial, initial_success, 0
        self.t0 = time.perf_counter()

    def update(self, row: dict) -> None:
        self.done += 1
        self.success += bool(row["success"])
        self.frames += int(row["length"])
        fps = self.frames / max(time.perf_counter() - self.t0, 1e-9)
        self.bar.set_postfix(success=f"{self.success}/{self.done}", fps=f"{fps:.0f}")
        self.bar.update(1)

    def close(self) -> None:
        self.bar.close()


def summary_table(rows: list[dict], root: Path, elapsed: float, new_frames: int) -> None:
    """Success by object x generator, mean length, causes; printed with rich."""
    from rich.console import Console
    from rich.table import Table

    groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for r in rows:
        groups[(r["object"], r["grasp_generator"])].append(r)
    table = Table(title=f"{root}: {len(rows)} episodes")
    for col in ("object", "generator", "episodes", "success", "mean length", "failure causes"):
        table.add_column(col)
    for (obj, gen), rs in sorted(groups.items()):
        causes: dict[str, int] = defaultdict(int)
        for r in rs:
            if not r["success"]:
                causes[str(r["cause"])] += 1
        rate = sum(bool(r["success"]) for r in rs) / len(rs)
        table.add_row(obj, gen, str(len(rs)), f"{rate:.2f}", f"{sum(r['length'] for r in rs) / len(rs):.0f}",
                      ", ".join(f"{k} {v}" for k, v in sorted(causes.items())) or "-")
    console = Console()
    console.print(table)
    if elapsed > 0:
        console.print(f"this run: {new_frames} frames in {elapsed:.1f} s ({new_frames / elapsed:.0f} frames/s)")
