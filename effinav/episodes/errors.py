"""Errors of a malformed episode file, in words that name the file, the episode and the field.

Episode files come from elsewhere (Habitat's splits, GOAT-Bench, hand edits), and one of the
wrong shape (an episode that is a number, a goal without ``object_id``, a distance that is a
word) would otherwise stop a command with a KeyError or TypeError from deep inside the
reader, naming neither the file nor the episode.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager


class EpisodeError(ValueError):
    """A malformed episode entry; the message names it and what is wrong."""


def _label(raw, number: int, kind: str) -> str:
    """How an entry is named in an error: by its ``episode_id`` where it has one, else by its
    place in the file (``episode 3 of the file``)."""
    if isinstance(raw, dict) and "episode_id" in raw:
        return f"{kind} {str(raw['episode_id'])!r}"
    return f"{kind} {number} of the file"


@contextmanager
def reading_entry(raw, number: int, kind: str = "episode") -> Iterator[None]:
    """Read the ``number``-th entry ``raw`` (from 1) inside this: an entry that is not a JSON
    object, or any error its reading raises, becomes an EpisodeError naming the entry."""
    label = _label(raw, number, kind)
    if not isinstance(raw, dict):
        raise EpisodeError(f"{label} is {type(raw).__name__} {raw!r:.40}, not a JSON object")
    with naming(label):
        yield


@contextmanager
def naming(label: str) -> Iterator[None]:
    """Errors raised while reading one entry become an EpisodeError that starts with
    ``label``; an EpisodeError, which names its entry already, passes as it is."""
    try:
        yield
    except EpisodeError:
        raise
    except KeyError as exc:
        raise EpisodeError(f"{label}: field {exc.args[0]!r} is missing") from None
    except (TypeError, AttributeError, ValueError) as exc:
        raise EpisodeError(f"{label}: a field has the wrong kind of value ({exc})") from None


@contextmanager
def in_file(source) -> Iterator[None]:
    """An EpisodeError raised while reading ``source`` gains the file's name in front."""
    try:
        yield
    except EpisodeError as exc:
        raise EpisodeError(f"{source}: {exc}") from None
