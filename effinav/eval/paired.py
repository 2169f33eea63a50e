"""How sure a difference in SPL between two runs on the same episodes is.

Per-episode SPL swings a lot (one long search can move a 40-episode mean by 0.01), so a
ratio of means alone does not say whether one agent is better or the episodes were kind to it.
Both runs saw the same episodes, so the episodes are resampled in pairs (a paired bootstrap):
the interval says how much the ratio would move with other episodes of the same kind.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RESAMPLES = 4000
"""Bootstrap resamples: enough for a 95 % interval stable to about 0.005 in the ratio."""


@dataclass(frozen=True)
class PairedRatio:
    """mean(B) / mean(A) - 1 over paired episodes, with a 95 % bootstrap interval."""

    episodes: int
    mean_a: float
    mean_b: float
    gain: float | None
    """mean_b / mean_a - 1; None when mean_a is 0 (no ratio to speak of)."""
    low: float | None
    high: float | None

    def text(self) -> str:
        if self.gain is None:
            return f"{self.episodes} episodes: A {self.mean_a:.3f}, B {self.mean_b:.3f}"
        return (f"{self.episodes} episodes: A {self.mean_a:.3f}, B {self.mean_b:.3f}, "
                f"B/A {self.gain:+.1%} (95 % paired bootstrap: {self.low:+.1%} to "
                f"{self.high:+.1%})")


def paired_ratio(a: list[float], b: list[float], resamples: int = RESAMPLES,
                 seed: int = 0) -> PairedRatio:
    """The gain of B over A (``a[i]`` and ``b[i]`` are one episode) with its interval. The
    seed is fixed, so a comparison printed twice reads the same."""
    if len(a) != len(b) or not a:
        raise ValueError(f"paired_ratio needs two equally long, non-empty lists, got "
                         f"{len(a)} and {len(b)} values")
    a_arr, b_arr = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    mean_a, mean_b = float(a_arr.mean()), float(b_arr.mean())
    if mean_a <= 0:
        return PairedRatio(len(a), mean_a, mean_b, None, None, None)
    picks = np.random.default_rng(seed).integers(0, len(a), size=(resamples, len(a)))
    sums_a, sums_b = a_arr[picks].sum(axis=1), b_arr[picks].sum(axis=1)
    ok = sums_a > 0
    gains = sums_b[ok] / sums_a[ok] - 1.0
    low, high = np.quantile(gains, [0.025, 0.975])
    return PairedRatio(len(a), mean_a, mean_b, mean_b / mean_a - 1.0, float(low), float(high))
