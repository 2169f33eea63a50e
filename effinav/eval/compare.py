"""Two evaluation runs side by side, on the episodes they have in common.

Only common episodes (same scene and episode id) are compared, so a run that is still going,
or one made with ``--limit``, is compared fairly with a complete one. Besides the tables, the
SPL gain of B over A comes with a paired bootstrap interval (is it more than the luck of the
episodes?), split by whether the VLM run made any decision (where the goal is seen in the
initial spin, a VLM agent and its baseline drive the same path), and the episodes that moved
most are listed: the ones to replay. Where the results carry it, each run's path is split into
searching and approaching (effinav.eval.path_split), to say whether the gain or the loss
came from the exploration decisions.
"""

from __future__ import annotations

import re
import shlex

from effinav.eval.decisions import choice_totals, costliest_decisions
from effinav.eval.metrics import aggregate
from effinav.eval.paired import paired_ratio
from effinav.eval.path_split import episode_split, path_split
from effinav.eval.report import SPLIT_NOTE, method_name, pct, split_table, table
from effinav.eval.results import result_key
from effinav.eval.run_setup import differences_text, setup_differences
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
           f"only in B: {len(b) - len(common)})", *_setup(run_a, run_b), ""]
    out += table(["run", "episodes", "SR↑", "SPL↑", "EoS↑"],
                 [[run, r.overall.episodes, pct(r.overall.sr), pct(r.overall.spl),
                   pct(r.overall.eos)] for run, r in (("A", report_a), ("B", report_b))])
    out += ["", *_spl_gain(common, a, b)]
    out += _path_splits(common, a, b)
    out += _choices(common, a, b)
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
    out += ["", *_largest_changes(common, a, b)]
    return "\n".join(out) + "\n"


MOST_CHANGED = 5
"""Episodes listed each way in "largest SPL changes"."""


def _spl(line: dict) -> float:
    return float(line.get("spl") or 0.0)


def _calls(line: dict) -> int:
    return int(line.get("vlm_calls") or 0)


def _setup(run_a: dict | None, run_b: dict | None) -> list[str]:
    """What was set up differently (from run.json), so that a gain is read against what was
    changed, and a change nobody meant (another step limit, another episode file) shows."""
    if run_a is None or run_b is None:
        return ["set up: unknown (a run folder has no run.json)"]
    changed = setup_differences(run_a, run_b)
    if not changed:
        return ["set up alike: the same agent, VLM, seed, detector, episode file and settings"]
    return [f"set up differently (A -> B): {differences_text(changed)}"]


def _spl_gain(common: list, a: dict, b: dict) -> list[str]:
    """The SPL gain of B over A with its interval, overall and split by VLM decisions. The
    episodes are taken in a fixed order (results arrive in the order episodes finished), so
    the interval does not depend on how the runs were scheduled."""
    common = sorted(common)

    def gain(keys: list) -> str:
        return paired_ratio([_spl(a[k]) for k in keys], [_spl(b[k]) for k in keys]).text()

    out = [f"SPL, B against A: {gain(common)}"]
    vlm_run, lines = ("B", b) if any(_calls(b[k]) for k in common) else ("A", a)
    decided = [k for k in common if _calls(lines[k])]
    if decided and len(decided) < len(common):
        rest = [k for k in common if not _calls(lines[k])]
        out += [f"- where {vlm_run} asked the VLM at least once: {gain(decided)}",
                f"- where {vlm_run} asked no VLM (both usually drive the same path): "
                f"{gain(rest)}"]
    return out


def _path_splits(common: list, a: dict, b: dict) -> list[str]:
    """Searching against approaching for both runs, over the episodes both succeeded in
    (so the two rows add up the same episodes); nothing when the lines cannot be split."""
    both = sorted(k for k in common if episode_split(a[k]) and episode_split(b[k]))
    if not both:
        return []
    rows = [(run, path_split([lines[k] for k in both])) for run, lines in (("A", a), ("B", b))]
    return ["", f"Where the path went, on the {len(both)} episodes both succeeded in. "
                f"{SPLIT_NOTE}", "", *split_table(rows)]


def _choices(common: list, a: dict, b: dict) -> list[str]:
    """Each run's exploration choices on the common episodes (effinav.eval.decisions), failures
    included; nothing unless both runs' lines list them."""
    totals = [(run, choice_totals([lines[k] for k in common])) for run, lines in
              (("A", a), ("B", b))]
    if any(t is None for _, t in totals):
        return []
    rows = [[run, t.episodes, t.choices, t.fallbacks, f"{t.driven_m:.1f}", f"{t.excess_m:.1f}",
             pct(t.costliest_tenth_share)] for run, t in totals]
    return ["", "Exploration choices (driven less progress toward the goal is their excess; "
                "see report.md's costliest decisions):", "",
            *table(["run", "episodes", "choices", "fallbacks", "driven m", "excess m",
                    "% of it in the costliest tenth"], rows)]


def _largest_changes(common: list, a: dict, b: dict) -> list[str]:
    """The episodes whose SPL moved most, each way."""
    moved = sorted((k for k in common if _spl(a[k]) != _spl(b[k])),
                   key=lambda k: _spl(b[k]) - _spl(a[k]))
    if not moved:
        return ["Episodes whose SPL differs: 0"]
    gains = [k for k in reversed(moved) if _spl(b[k]) > _spl(a[k])][:MOST_CHANGED]
    losses = [k for k in moved if _spl(b[k]) < _spl(a[k])][:MOST_CHANGED]
    picks = gains + losses
    rows = [[f"`{k[0]}`", k[1], a[k].get("goal"),
             f"{float(a[k].get('geodesic_distance') or 0.0):.1f}",
             f"{_spl(a[k]):.2f}", f"{_spl(b[k]):.2f}", f"{_spl(b[k]) - _spl(a[k]):+.2f}",
             a[k].get("steps", "-"), b[k].get("steps", "-"), _calls(b[k]),
             _costliest_choice(a[k]), _costliest_choice(b[k])] for k in picks]
    return [f"Episodes whose SPL differs: {len(moved)}; the largest changes each way "
            f"(at most {MOST_CHANGED}), with each run's costliest choice (step: excess m), "
            "the step to open first:", "",
            *table(["scene", "episode", "goal", "geodesic m", "SPL A", "SPL B", "ΔSPL",
                    "steps A", "steps B", "VLM calls B", "costliest choice A",
                    "costliest choice B"], rows), *_watch_commands(picks, a, b)]


def _watch_commands(picks: list, a: dict, b: dict) -> list[str]:
    """For each listed episode whose lines carry their commands (app.rerun_command), the
    commands that record it as A ran it and as B ran it, and the compare of the two."""
    found = []
    for key in picks:
        command_a, command_b = a[key].get("command"), b[key].get("command")
        if not command_a or not command_b:
            continue
        name = re.sub(r"[^A-Za-z0-9._-]+", "_", f"{key[0]}-{key[1]}")
        found += [f"# {key[0]} episode {key[1]}",
                  shlex.join([*command_a, "--out", f"A-{name}.rrd"]),
                  shlex.join([*command_b, "--out", f"B-{name}.rrd"]),
                  f"effinav compare A-{name}.rrd B-{name}.rrd"]
    if not found:
        return []
    return ["", "To watch them: each episode recorded as A ran it and as B ran it, then the "
            "two side by side (where the first divergence is the step to open):", "", "```",
            *found, "```"]


def _costliest_choice(line: dict) -> str:
    """The episode's choice with the largest excess as "step: metres", or "-"."""
    top = costliest_decisions([line], count=1)
    return f"{top[0].step}: {round(top[0].excess_m, 1) + 0.0:.1f}" if top else "-"  # no "-0.0"


def _delta(x: float | None, y: float | None) -> str:
    return "-" if x is None or y is None else f"{100 * (y - x):+.1f}"


def _verdict(line: dict) -> str:
    return "success" if line.get("success") else f"failure ({line.get('failure') or '?'})"
