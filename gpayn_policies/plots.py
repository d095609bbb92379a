"""Learning-curve and comparison plots (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def learning_curve(history: list[dict], path: Path, title: str) -> None:
    """Success rate (with its 95 % interval) and evaluation return vs environment steps."""
    if not history:
        return
    steps = [h["step"] for h in history]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    ax1.plot(steps, [h["success_rate"] for h in history], "o-", color="C0", label="success rate")
    ax1.fill_between(steps, [h["ci_low"] for h in history], [h["ci_high"] for h in history], color="C0", alpha=0.2,
                     label="95% Wilson interval")
    ax1.set(xlabel="environment steps", ylabel="success rate (deterministic eval)", ylim=(-0.02, 1.02))
    ax1.legend(loc="upper left")
    ax2.plot(steps, [h["eval_return"] for h in history], "o-", color="C1")
    ax2.set(xlabel="environment steps", ylabel="mean evaluation return")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def comparison(curves: dict[str, list[dict]], demo_success: float | None, path: Path, title: str) -> None:
    """Fig.-5-style plot: success rate vs env steps per method, the demo pipeline as a horizontal line."""
    fig, ax = plt.subplots(figsize=(8, 5))
    markers = "osD^vP"
    for i, (name, hist) in enumerate(curves.items()):
        if hist:
            # distinct markers, shrinking sizes and line widths keep methods with identical values visible
            ax.plot([h["step"] for h in hist], [h["success_rate"] for h in hist], marker=markers[i % len(markers)],
                    ms=11 - 2 * i, lw=3.5 - 0.7 * i, color=f"C{i}", label=name, alpha=0.85)
    if demo_success is not None:
        ax.axhline(demo_success, color="k", ls="--", label=f"demo pipeline ({demo_success:.2f})")
    ax.set(xlabel="environment steps", ylabel="success rate (deterministic eval)", ylim=(-0.02, 1.05))
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
