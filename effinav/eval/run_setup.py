"""What two evaluation runs were set up with, and where they differ.

A run folder's ``run.json`` says what was run: agent, VLM, seed, detector, episode file and
the resolved config. A resume must be the same run (else its lines would mix two
experiments), and a comparison of two runs should say what was changed between them (a
different step limit, say, makes the SPL of the two unequal for reasons no decision explains).
Both read the differences from here, so they agree on what counts as changed.
"""

from __future__ import annotations

import json
from typing import Any

from effinav.config import to_dict
from effinav.settings import RunConfig

SAME_RUN_KEYS = ("agent", "vlm", "vlm_model", "vlm_then", "seed", "detector", "segmenter",
                 "episodes_file")
"""The keys of run.json, besides ``config``, that make a run what it is."""
ADDED_RUN_KEYS = {"vlm_then": None, "detector": "auto", "segmenter": None}
"""Keys of run.json added since runs were first written, with the value an older run had (its
detector was always the default), so an older run still resumes."""


def setup_differences(before: dict, now: dict) -> list[tuple[str, Any, Any]]:
    """``(name, before's value, now's value)`` for each key of :data:`SAME_RUN_KEYS` and each
    setting (named ``config SECTION.KEY``) that differs. A key or setting added since
    ``before`` was written counts as its default there."""
    def value(run: dict, key: str):
        return run.get(key, ADDED_RUN_KEYS.get(key))

    changed = [(key, value(before, key), value(now, key)) for key in SAME_RUN_KEYS
               if value(before, key) != value(now, key)]
    return changed + [(f"config {key}", x, y)
                      for key, x, y in config_differences(before.get("config"), now.get("config"))]


def config_differences(before, now) -> list[tuple[str, Any, Any]]:
    """``(SECTION.KEY, before's value, now's value)`` for each setting of two config dicts
    that differs, in key order; a setting added since ``before`` was written counts as its
    default there."""
    defaults = to_dict(RunConfig())
    earlier, later = _with_defaults(before, defaults), _with_defaults(now, defaults)
    return [(key, _at(earlier, key), _at(later, key)) for key in _differences(earlier, later)]


def differences_text(changed: list[tuple[str, Any, Any]]) -> str:
    """:func:`setup_differences` in words: ``vlm "oracle" -> "oracle:0.2"; config
    episode.max_steps 500 -> 300``."""
    return "; ".join(f"{name} {_shown(x)} -> {_shown(y)}" for name, x, y in changed)


def _shown(value) -> str:
    return json.dumps(value) if isinstance(value, (str, bool)) or value is None else str(value)


def _with_defaults(config, defaults):
    """An earlier run's config dict with the settings added since filled in at their
    defaults: a new setting at its default changes nothing, so it must not stop a resume."""
    if not isinstance(config, dict) or not isinstance(defaults, dict):
        return config
    filled = dict(defaults)
    for key, value in config.items():
        filled[key] = _with_defaults(value, defaults.get(key))
    return filled


def _differences(a, b, prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two config dicts (a key only one has counts)."""
    if not isinstance(a, dict) or not isinstance(b, dict):
        return [prefix.rstrip(".") or "(all)"] if a != b else []
    return [d for k in sorted(set(a) | set(b))
            for d in _differences(a.get(k), b.get(k), f"{prefix}{k}.")]


def _at(config, dotted: str):
    """The value at a dotted key (None where the dict lacks it; the whole for ``(all)``)."""
    if dotted == "(all)":
        return config
    for part in dotted.split("."):
        if not isinstance(config, dict):
            return None
        config = config.get(part)
    return config
