"""Two evaluation runs side by side, on the episodes they have in common.

Only common episodes (same scene and episode id) are compared, so a run that is still going,
or one made with ``--limit``, is compared fairly with a complete one.
"""

from __future__ import annotations

from effinav.eval.metrics import aggregate
from effinav.eval.report import method_name, pct, table
from effinav.eval.results import result_key
from effinav.eval.summary import line_metrics


def compare_runs(name_a: str, lines_a: list[dict], name_b: str, lines_b: list[dict],
                 run_a: dict | None = None, run_b: dict | None = None) -> str:
    """The comparison as text: overall table, per-scene deltas, episodes whose success
    differs. ValueError when the runs share no episode."""
    a = {result_key(line): line for line in lines_a}
    b = {result_key(line): line for line in lines_b}
    common = [k for k in a if k in b]
    if not common:
        raise ValueError(f"{name_a} and {name_b} have no episode in common")
    report_a = aggregate([line_metrics(a[k]) for k in common])
    report_b = aggregate([line_metrics(b[k]) for k in common])
    label_a = f"A: {name_a} ({method_name(run_a)})" if run_a else f"A: {name_a}"
    label_b = f"B: {name_b} ({method_name(run_b)})" if run_b else f"B: {name_b}"
    out = [label_a, label_b,
           f"episodes in common: {len(common)} (only in A: {len(a) - len(common)}, "
           f"only in B: {len(b) - len(common)})", ""]
    out += table(["run", "episodes", "SR↑", "SPL↑", "EoS↑"],
                 [[run, r.overall.episodes, pct(r.overall.sr), pct(r.overall.spl),
                   pct(r.overall.eos)] for run, r in (("A", report_a), ("B", report_b))])
    out += ["", "Per scene (B - A, percentage points):", ""]
    rows = []
    for scene, sa in report_a.per_scene.items():
        sb = report_b.per_scene[scene]
        rows.append([f"`{scene}`", sa.episodes, pct(sa.sr), pct(sb.sr), _delta(sa.sr, sb.sr),
                     pct(sa.spl), pct(sb.spl), _delta(sa.spl, sb.spl),
                     pct(sa.eos), pct(sb.eos), _delta(sa.eos, sb.eos)])
    out += table(["scene", "episodes", "SR A", "SR B", "ΔSR", "SPL A", "SPL B", "ΔSPL",
                  "EoS A", "EoS B", "ΔEoS"], rows)
    differ = [k for k in common if bool(a[k].get("success")) != bool(b[k].get("success"))]
    out += ["", f"Episodes where success differs: {len(differ)}", ""]
    if differ:
        out += table(["scene", "episode", "goal", "A", "B"],
                     [[f"`{k[0]}`", k[1], a[k].get("goal"), _verdict(a[k]), _verdict(b[k])]
                      for k in differ])
    return "\n".join(out) + "\n"


def _delta(x: float | None, y: float | None) -> str:
    return "-" if x is None or y is None else f"{100 * (y - x):+.1f}"


def _verdict(line: dict) -> str:
    return "success" if line.get("success") else f"failure ({line.get('failure') or '?'})"
