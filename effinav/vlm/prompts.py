"""Load and fill the VQA prompt templates kept as plain text in the repository's ``prompts/``.

Prompts live in files rather than in code so that they can be read, diffed and tuned without
touching Python, and so that a run can be repeated with another prompt set
(``EFFINAV_PROMPTS_DIR``). A field is ``{name}`` with ``name`` a Python identifier; every other
brace is literal, which keeps JSON examples (the detection prompt) readable without escaping.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import effinav

PROMPTS_DIR_ENV = "EFFINAV_PROMPTS_DIR"
"""Environment variable that points at a folder of templates to use instead of the default."""



class PromptError(LookupError):
    """A template that does not exist, or one rendered without all of its fields."""


_FIELD = re.compile(r"\{([A-Za-z_][A-Za-z0-9_]*)\}")


def default_prompts_dir() -> Path:
    """``$EFFINAV_PROMPTS_DIR`` when set, else the package's ``prompts/``.

    In a checkout ``effinav/prompts`` is a link to the repository's ``prompts/``, where the
    templates live; an installed wheel holds a copy there (package data follows the link). A
    checkout whose git made no links (``core.symlinks`` off) has a small text file there
    instead, so the repository's folder is then read directly."""
    override = os.environ.get(PROMPTS_DIR_ENV)
    if override:
        return Path(override)
    package = Path(effinav.__file__).resolve().parent
    inside = package / "prompts"
    return inside if inside.is_dir() else package.parent / "prompts"


def available_prompts(prompts_dir: str | Path | None = None) -> list[str]:
    """Names of the templates in a folder (file names without ``.txt``), sorted."""
    folder = Path(prompts_dir) if prompts_dir is not None else default_prompts_dir()
    return sorted(path.stem for path in folder.glob("*.txt"))


def load_prompt(name: str, prompts_dir: str | Path | None = None) -> str:
    """The raw text of template ``name``, without its trailing newline."""
    folder = Path(prompts_dir) if prompts_dir is not None else default_prompts_dir()
    path = folder / f"{name}.txt"
    if not path.is_file():
        known = ", ".join(available_prompts(folder)) or "none"
        raise PromptError(f"no prompt template {name!r} in {folder} (available: {known})")
    return path.read_text(encoding="utf-8").rstrip("\n")


def template_fields(text: str) -> list[str]:
    """The field names a template uses, in order of first appearance."""
    return list(dict.fromkeys(_FIELD.findall(text)))


def render(name: str, prompts_dir: str | Path | None = None, **fields: object) -> str:
    """Template ``name`` with its ``{field}`` slots filled from ``fields``.

    Fields the template does not use are ignored (a user may shorten a template); a field it uses
    but that is not given is an error naming the template and every missing field.
    """
    text = load_prompt(name, prompts_dir)
    missing = [field for field in template_fields(text) if field not in fields]
    if missing:
        raise PromptError(
            f"prompt template {name!r} needs field(s) {', '.join(missing)}; "
            f"given: {', '.join(sorted(fields)) or 'none'}"
        )
    return _FIELD.sub(lambda match: str(fields[match.group(1)]), text)
