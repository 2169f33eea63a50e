"""Build a VLM from the CLI's ``--vlm NAME[:ARG]`` plus ``--vlm-url/--vlm-model/--vlm-timeout``.

Backends register a builder under a name, so a module outside this folder (a robot-side
service, say) adds itself with :func:`register_backend` without this file knowing about it.
A builder is called as ``builder(arg, url=..., model=..., timeout=..., **kw)`` where ``arg``
is the text after the colon (or None) and returns a :class:`VLM`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from effinav.vlm.base import VLM
from effinav.vlm.openai_client import DEFAULT_URL, OpenAICompatibleVLM
from effinav.vlm.replay import ReplayVLM
from effinav.vlm.transformers_backend import TransformersVLM

Builder = Callable[..., VLM]
OPTIONS = ("url", "model", "timeout")


@dataclass(frozen=True)
class Backend:
    builder: Builder
    reads: frozenset[str]
    """Which of :data:`OPTIONS` the builder uses."""


_BACKENDS: dict[str, Backend] = {}


def backend_name(spec: str) -> str:
    """The backend a ``--vlm`` spec names, read as :func:`make_vlm` reads it: the text before
    the colon, any case, spaces trimmed (``"Oracle:0.2"`` -> ``"oracle"``)."""
    return spec.partition(":")[0].strip().lower()


def register_backend(name: str, builder: Builder, replace: bool = False,
                     reads: tuple[str, ...] = OPTIONS) -> None:
    """Make ``--vlm name`` build a VLM with ``builder``; a second registration needs replace.
    ``reads`` names the options of :data:`OPTIONS` the builder uses; the others are refused
    when given (see :func:`check_options`)."""
    key = name.lower()
    if key in _BACKENDS and not replace:
        raise ValueError(f"a VLM backend named {name!r} is already registered")
    _BACKENDS[key] = Backend(builder, frozenset(reads))


def check_options(spec: str, url: str | None = None, model: str | None = None,
                  timeout: float | None = None) -> None:
    """A ValueError naming each ``--vlm-url/--vlm-model/--vlm-timeout`` given to a backend
    that never reads it: ``--vlm oracle --vlm-model qwen`` ran the stand-in, and the model
    named in the command line, and in run.json, was never asked. An unknown backend passes
    (:func:`make_vlm` names it)."""
    backend = _BACKENDS.get(backend_name(spec))
    if backend is None:
        return
    given = {"url": url, "model": model, "timeout": timeout}
    unread = [name for name in OPTIONS if given[name] is not None and name not in backend.reads]
    if unread:
        flags = " and ".join(f"--vlm-{name}" for name in unread)
        readers = " or ".join(f"--vlm {n}" for n, b in sorted(_BACKENDS.items())
                              if set(unread) <= b.reads)
        raise ValueError(f"{flags}: --vlm {backend_name(spec)} does not read "
                         f"{'it' if len(unread) == 1 else 'them'}; "
                         f"{'it is' if len(unread) == 1 else 'they are'} for {readers}")


def available_backends() -> list[str]:
    """The registered backend names, sorted."""
    return sorted(_BACKENDS)


def make_vlm(
    spec: str,
    url: str | None = None,
    model: str | None = None,
    timeout: float | None = None,
    **kw: object,
) -> VLM:
    """The VLM ``spec`` names: ``openai``, ``transformers``, ``replay:FILE``,
    ``oracle[:ERROR_RATE[:SEED]]`` or a registered one.

    For ``openai`` and ``transformers`` an ARG after the colon is the model (the same as
    ``model``); ``timeout`` None keeps the backend's default; ``kw`` goes to the builder.
    """
    name, _, arg = spec.partition(":")
    backend = _BACKENDS.get(backend_name(spec))
    if backend is None:
        raise ValueError(
            f"unknown VLM backend {name!r} in --vlm {spec!r}; available: "
            f"{', '.join(available_backends())}"
        )
    check_options(spec, url, model, timeout)
    return backend.builder(arg or None, url=url, model=model, timeout=timeout, **kw)


def _model_from(arg: str | None, model: str | None, backend: str) -> str | None:
    if arg and model and arg != model:
        raise ValueError(f"--vlm {backend}:{arg} and --vlm-model {model} name different models")
    return arg or model


def _build_openai(arg, url, model, timeout, **kw) -> VLM:
    if timeout is not None:
        kw["timeout_s"] = timeout
    return OpenAICompatibleVLM(url or DEFAULT_URL, _model_from(arg, model, "openai"), **kw)


def _build_transformers(arg, url, model, timeout, **kw) -> VLM:
    path = _model_from(arg, model, "transformers")
    if path is None:
        raise ValueError("--vlm transformers needs the model folder: --vlm-model PATH")
    return TransformersVLM(path, timeout_s=timeout, **kw)


def _build_replay(arg, url, model, timeout, **kw) -> VLM:
    """``--vlm replay:FILE``; ``then`` in ``kw`` is the backend that takes over when the
    file runs out (``--vlm-then``)."""
    if not arg:
        raise ValueError("--vlm replay needs the answers file: --vlm replay:FILE.jsonl")
    if not Path(arg).is_file():
        raise ValueError(f"--vlm replay:{arg}: no answers file there (one "
                         '{"answer": "..."} per line)')
    return ReplayVLM(arg, **kw)


def _build_oracle(arg, url, model, timeout, **kw) -> VLM:
    """``--vlm oracle[:ERROR_RATE[:SEED]]``, the ground-truth stand-in; imported on use, since
    it pulls in the simulator's vocabulary and perception code that real backends never need.
    SEED draws another set of errors at the same rate (default 0), so a result at a rate can be
    given with its spread over error draws."""
    from effinav.vlm.oracle import OracleVLM

    if arg:
        rate_text, has_seed, seed_text = arg.partition(":")
        kw["error_rate"] = _oracle_rate(arg, rate_text)
        if has_seed:
            kw["seed"] = _oracle_seed(arg, seed_text, kw["error_rate"])
    return OracleVLM(**kw)


def _oracle_rate(arg: str, text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ValueError(
            f"--vlm oracle:{arg}: the text after the colon is the error rate, a number in "
            "[0, 1] (e.g. oracle:0.1), optionally followed by :SEED (e.g. oracle:0.1:3)"
        ) from None


def _oracle_seed(arg: str, text: str, rate: float) -> int:
    if not text.strip().isdigit():
        raise ValueError(f"--vlm oracle:{arg}: the text after the second colon is the seed of "
                         "the errors, a whole number of 0 or more (e.g. oracle:0.1:3)")
    if rate == 0:
        raise ValueError(f"--vlm oracle:{arg}: a seed draws the errors, and an error rate of 0 "
                         "makes none; give a rate above 0 (e.g. oracle:0.1:3)")
    return int(text)


register_backend("openai", _build_openai)
register_backend("transformers", _build_transformers, reads=("model", "timeout"))
register_backend("replay", _build_replay, reads=())
register_backend("oracle", _build_oracle, reads=())
