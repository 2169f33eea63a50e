"""The report's PNG plots: SR/SPL per scene, EoS across scenes, failure causes by category.

Figures are built with ``matplotlib.figure.Figure`` and saved through the Agg canvas, never
pyplot: no GUI backend, no global state, safe in any process.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from effinav.eval.failures import FAILURE_CAUSES

CAUSE_COLORS = dict(zip(FAILURE_CAUSES, ("#4c72b0", "#dd8452", "#c44e52", "#8172b3", "#937860"),
                        strict=True))


def write_plots(summary: dict, folder) -> list[Path]:
    """Write per_scene.png, eos.png and failures.png into ``folder``; their paths."""
    folder = Path(folder)
    written = []
    for name, draw in (("per_scene.png", _per_scene), ("eos.png", _eos),
                       ("failures.png", _failures)):
        fig = draw(summary)
        path = folder / name
        fig.savefig(path, dpi=100)
        written.append(path)
    return written


def _wide(count: int, height: float = 4.0) -> Figure:
    """A figure wide enough for ``count`` labelled bars."""
    return Figure(figsize=(max(6.0, 0.45 * count + 2.0), height), layout="constrained")


def _per_scene(summary: dict) -> Figure:
    scenes = list(summary["per_scene"])
    fig = _wide(len(scenes))
    ax = fig.add_subplot()
    x = np.arange(len(scenes))
    sr = [100 * summary["per_scene"][s]["SR"] for s in scenes]
    spl = [100 * summary["per_scene"][s]["SPL"] for s in scenes]
    ax.bar(x - 0.2, sr, 0.4, label="SR")
    ax.bar(x + 0.2, spl, 0.4, label="SPL")
    ax.axhline(100 * summary["SR"], color="C0", linestyle="--", linewidth=1, label="SR overall")
    ax.axhline(100 * summary["SPL"], color="C1", linestyle="--", linewidth=1,
               label="SPL overall")
    ax.set_xticks(x, scenes, rotation=60, ha="right", fontsize=8)
    ax.set_ylim(0, 100)
    ax.set_ylabel("%")
    ax.set_title("SR and SPL per scene")
    ax.legend(fontsize=8)
    return fig


def _eos(summary: dict) -> Figure:
    values = [100 * r["EoS"] for r in summary["per_scene"].values() if r["EoS"] is not None]
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.add_subplot()
    spread = summary["eos_across_scenes"]
    if values:
        ax.hist(values, bins=np.linspace(0, 100, 21), color="#55a868", edgecolor="white")
        ax.axvline(100 * spread["median"], color="k", linewidth=1.5, label="median")
        ax.axvline(100 * spread["mean"], color="k", linestyle="--", linewidth=1, label="mean")
        ax.legend(fontsize=8)
    cv = "-" if spread["cv"] is None else f"{spread['cv']:.3f}"
    left_out = len(spread["scenes_without_eos"])
    ax.set_title(f"EoS across {len(values)} scenes (CV {cv}; {left_out} with SR = 0 left out)",
                 fontsize=10)
    ax.set_xlim(0, 100)
    ax.set_xlabel("EoS (%)")
    ax.set_ylabel("scenes")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    return fig


def _failures(summary: dict) -> Figure:
    by_category = summary["failures_by_category"]
    categories = list(by_category)
    fig = _wide(len(categories))
    ax = fig.add_subplot()
    x = np.arange(len(categories))
    bottom = np.zeros(len(categories))
    for cause in FAILURE_CAUSES:
        counts = np.array([by_category[c][cause] for c in categories], dtype=float)
        ax.bar(x, counts, 0.6, bottom=bottom, label=cause, color=CAUSE_COLORS[cause])
        bottom += counts
    ax.set_xticks(x, categories, rotation=60, ha="right", fontsize=8)
    ax.set_ylabel("failed episodes")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_title("Failure causes by goal category" if categories else "No failures")
    ax.legend(fontsize=8)
    return fig
