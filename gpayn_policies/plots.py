"""Learning-curve and comparison plots (matplotlib, Agg backend)."""

from __future__ import annotations

import zlib
from pathlib import Path

import matplotlib
import numpy as np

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


def method_style(name: str, variants: tuple[str, ...] = ()) -> tuple[str, str]:
    """(colour, marker) of a method, fixed by name so a method looks the same in every panel and figure whichever
    subset of methods a pair ran: G-PAYN first (blue, as in every figure so far), then the registry's order.
    Unregistered names (``--variant`` labels) follow: the ``variants`` of one figure in their order, so no two of
    them share a style there; a name not listed gets a slot from a stable hash of it."""
    from gpayn_policies.methods import available

    names = ["gpayn", *(n for n in available() if n != "gpayn")]
    if name in names:
        i = names.index(name)
    elif name in variants:
        i = len(names) + variants.index(name)
    else:
        i = len(names) + zlib.crc32(name.encode()) % 4
    return f"C{i % 10}", "osD^vPX*"[i % 8]


def comparison(results: dict, path: Path, title: str, ax: plt.Axes | None = None) -> None:
    """Fig.-5-style plot from ``results.json`` content: per method the mean success across seeds with a band (the
    95 % Student-t interval when there are several seeds, clipped to [0, 1]), the demo pipeline as a dashed line
    (its dataset's rate) and, when ``results`` has one, a dotted line (its rate on the evaluation states).
    With ``ax`` it draws into that panel (grids of pairs) instead of writing ``path``. The legend sits right of the
    axes: inside, it hid curves once a pair had five methods."""
    from gpayn_policies.methods import available
    from gpayn_policies.results import t_interval

    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(10.5, 5))
    variants = tuple(sorted(n for n in results["methods"] if n not in available()))
    for name, m in results["methods"].items():
        curves = [c for c in m["seeds"].values() if c["steps"]]
        if not curves:
            continue
        color, marker = method_style(name, variants)
        n = min(len(c["steps"]) for c in curves)  # seeds still running have fewer evaluations
        steps = curves[0]["steps"][:n]
        values = np.array([c["success"][:n] for c in curves])
        mean = values.mean(axis=0)
        label = f"{name} ({len(curves)} seed{'s' if len(curves) > 1 else ''})"
        ax.plot(steps, mean, marker=marker, ms=7, lw=2, color=color, label=label)
        if len(curves) > 1:
            band = np.array([t_interval(list(values[:, j])) for j in range(n)]).clip(0, 1)
            ax.fill_between(steps, band[:, 0], band[:, 1], color=color, alpha=0.18)
    demo = results.get("demo_success")
    if demo is not None:
        ax.axhline(demo, color="k", ls="--", label=f"demo pipeline ({demo:.2f})")
    states = (results.get("pipeline") or {}).get("states")
    if states:  # the bar the curves are paired with: the same states as every evaluation
        ax.axhline(sum(states) / len(states), color="0.45", ls=":", lw=2,
                   label=f"demo pipeline, eval states ({sum(states)}/{len(states)})")
    ax.set(xlabel="environment steps", ylabel="success rate (deterministic eval)", ylim=(-0.02, 1.05))
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    multi = any(len(m["seeds"]) > 1 for m in results["methods"].values())
    ax.legend(fontsize=8, title="bands: 95 % t-interval\nacross seeds" if multi else None, title_fontsize=8,
              loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    if own:
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
