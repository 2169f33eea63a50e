"""From ``--agent`` and ``--vlm`` (and their options) to an Agent instance."""

from __future__ import annotations

import argparse

from app.commands.common import given_seed, positive_float
from effinav.agents.base import Agent
from effinav.perception.gt_detector import GroundTruthDetector
from effinav.settings import RunConfig

AGENTS = ("effinav", "frontier", "random")


def add_agent_args(parser: argparse.ArgumentParser, default: str = "frontier") -> None:
    parser.add_argument("--agent", default=default, choices=AGENTS,
                        help=f"which policy drives the robot (default {default})")
    vlm = parser.add_argument_group("VLM (for --agent effinav)")
    vlm.add_argument("--vlm", default=None,
                     help="openai | transformers | oracle[:ERROR_RATE[:SEED]] | replay:FILE.jsonl "
                          "(default oracle, the offline ground-truth stand-in)")
    vlm.add_argument("--vlm-url", help="OpenAI-compatible endpoint, e.g. "
                                       "http://127.0.0.1:8000/v1 (key: EFFINAV_VLM_API_KEY)")
    vlm.add_argument("--vlm-model", help="model name (openai) or local folder (transformers)")
    vlm.add_argument("--vlm-timeout", type=positive_float, help="seconds per VLM request")
    vlm.add_argument("--vlm-then", metavar="SPEC",
                     help="with --vlm replay:FILE: the backend that answers once the file "
                          "runs out (e.g. oracle; --vlm-url/--vlm-model/--vlm-timeout are "
                          "then its own), to go on after a replayed run's changed answer")
    det = parser.add_argument_group("goal detection")
    det.add_argument("--detector", default="auto", choices=("auto", "gt", "vlm", "none"),
                     help="gt: the simulator's ground truth; vlm: Qwen2.5-VL grounding through "
                          "the --vlm backend; none: never detect (map only); auto (default): "
                          "gt in simulators, else vlm, or none when --vlm is the oracle")
    det.add_argument("--segmenter", default=None,
                     help="the masks of --detector vlm: depth (default, no weights) or "
                          "mobilesam[:PATH/mobile_sam.pt]")


def build_agent(args: argparse.Namespace, config: RunConfig, room_lookup=None,
                has_ground_truth: bool = True) -> Agent:
    """``room_lookup(x, y) -> RoomAt`` is simulator ground truth, given only to the oracle
    stand-in VLM; ``has_ground_truth`` says whether observations carry the simulator's
    semantic images (False for real cameras and recordings)."""
    if args.agent == "random":
        from effinav.agents.random_agent import RandomAgent

        return RandomAgent(seed=given_seed(args))
    if args.agent == "effinav" and not has_ground_truth and _is_oracle(args):
        raise ValueError(
            "--vlm oracle answers from simulator ground truth, which real frames do not have: "
            "give a real VLM (--vlm openai --vlm-url URL, --vlm transformers, "
            "--vlm replay:FILE.jsonl), or --agent frontier to map without decisions")
    if args.agent == "frontier":
        from effinav.agents.frontier import FrontierAgent

        return FrontierAgent(build_detector(args, config, has_ground_truth), config.agent)
    from effinav.agents.effinav_agent import EffiNavAgent

    vlm = build_vlm(args, room_lookup)
    detector = build_detector(args, config, has_ground_truth, vlm=vlm)
    return EffiNavAgent(vlm, detector, config.agent, config.effinav)


def build_detector(args: argparse.Namespace, config: RunConfig, has_ground_truth: bool,
                   vlm=None):
    """The goal detector: ground truth where a simulator gives it (and --detector auto), else
    Qwen2.5-VL grounding through the VLM backend, with the chosen segmenter for masks.

    ``vlm`` is the agent's own, when it has one: one backend answers both, so a local model is
    loaded once, and a replay file is read by one reader in the order the questions come (two
    readers each started at its first line)."""
    kind = detector_kind(args, has_ground_truth)
    _check_detector(kind, has_ground_truth, stand_in=False)
    if kind == "gt":
        return GroundTruthDetector(config.gt_detector)
    if kind == "none":
        # Real frames and only the offline oracle: nothing can ground the goal, so the agent
        # maps and explores and never claims a find (the summary says detector: none).
        from effinav.perception.no_detector import NoDetector

        return NoDetector()
    from effinav.perception.qwen_detector import VLMDetector
    from effinav.perception.segmenter import make_segmenter

    vlm = vlm if vlm is not None else build_vlm(args)
    _check_detector(kind, has_ground_truth, stand_in=getattr(vlm, "is_stand_in", False))
    return VLMDetector(vlm, segmenter=make_segmenter(getattr(args, "segmenter", None)))


def _check_detector(kind: str, has_ground_truth: bool, stand_in: bool) -> None:
    """A ValueError for a detector that cannot work: ground truth on real frames, or
    grounding through a stand-in VLM (``stand_in``), which answers no detection question."""
    if kind == "gt" and not has_ground_truth:
        raise ValueError("--detector gt reads simulator ground truth, which real frames do not "
                         "have; use --detector vlm with a real --vlm, or --detector none")
    if kind == "vlm" and stand_in:
        raise ValueError("the oracle stand-in cannot detect objects; use --detector gt in the "
                         "simulator, or a real --vlm (openai, transformers) for --detector vlm")


def detector_kind(args: argparse.Namespace, has_ground_truth: bool) -> str:
    """``gt``, ``none`` or ``vlm``: what ``--detector`` asks for, ``auto`` resolved."""
    choice = getattr(args, "detector", "auto")
    if choice != "auto":
        return choice
    return "gt" if has_ground_truth else "none" if _is_oracle(args) else "vlm"


def check_agent_args(args: argparse.Namespace, has_ground_truth: bool = True) -> None:
    """Before anything runs: a ValueError when ``--vlm`` names a backend this run never asks
    (``--agent frontier --vlm openai`` measured the frontier agent and said nothing), a
    PromptError when a template the run renders is missing or needs a field it does not
    give, or a ValueError when an ``--vlm openai`` server does not answer or refuses the
    key (otherwise every decision of every episode would wait out its retries and fall back
    to the nearest frontier).
    Without ``--vlm-model`` the model the server lists becomes ``args.vlm_model``.
    The detector and ``--segmenter`` are checked too: ground truth on real frames, grounding
    through the oracle stand-in, or a segmenter unknown or given where no VLM detector uses
    it, is a ValueError (an evaluation made each of them an error line per episode)."""
    from effinav.vlm.factory import OPTIONS, backend_name, check_options

    _check_detector(detector_kind(args, has_ground_truth), has_ground_truth,
                    stand_in=_is_oracle(args))
    _check_segmenter(args, has_ground_truth)
    if not _asks_vlm(args, has_ground_truth):
        given = [f"--vlm-{name}" for name in (*OPTIONS, "then")
                 if getattr(args, f"vlm_{name}", None) is not None]
        if getattr(args, "vlm", None) is not None:
            given.insert(0, f"--vlm {args.vlm}")
        if given:
            raise ValueError(f"{' and '.join(given)} {'is' if len(given) == 1 else 'are'} "
                             f"never asked: the {args.agent} agent makes no VLM decisions "
                             "and --detector does not ground with it; use --agent effinav, "
                             "or --detector vlm")
        return
    _check_then(args, has_ground_truth)
    check_options(answering_spec(args), getattr(args, "vlm_url", None),
                  getattr(args, "vlm_model", None), getattr(args, "vlm_timeout", None))
    _check_prompts(args, has_ground_truth)
    if backend_name(answering_spec(args)) != "openai":
        return  # building another backend to ask would load a local model twice
    from effinav.vlm.base import VLMError

    vlm = build_vlm(args)
    vlm = getattr(vlm, "then", None) or vlm  # the server that answers after a replay
    try:
        vlm.check_server()
    except VLMError as exc:
        raise ValueError(str(exc)) from None
    if getattr(args, "vlm_model", None) is None:
        args.vlm_model = vlm.model  # the served one: run.json says which model answered


def _check_segmenter(args: argparse.Namespace, has_ground_truth: bool) -> None:
    """``--segmenter`` cuts the masks of the VLM detector's boxes; with any other detector
    (the simulator's ground truth, say) it was dropped without a word."""
    spec = getattr(args, "segmenter", None)
    if spec is None:
        return
    from effinav.perception.segmenter import parse_segmenter_spec

    parse_segmenter_spec(spec)  # a ValueError for an unknown one
    kind = detector_kind(args, has_ground_truth)
    if kind != "vlm":
        raise ValueError(f"--segmenter {spec} is never used: it cuts the masks of --detector "
                         f"vlm, and this run's detector is {kind}")


def _check_prompts(args: argparse.Namespace, has_ground_truth: bool) -> None:
    """The templates this run will render, rendered once now (a PromptError naming the
    template): an evaluation would otherwise turn every episode into an error line."""
    if getattr(args, "agent", "frontier") == "effinav":
        from effinav.agents.effinav_agent import check_prompts

        check_prompts()
    if detector_kind(args, has_ground_truth) == "vlm":
        from effinav.perception.qwen_detector import check_detect_prompt

        check_detect_prompt()


def _asks_vlm(args: argparse.Namespace, has_ground_truth: bool) -> bool:
    """Whether this run's agent or detector asks the ``--vlm`` backend (see build_detector)."""
    return (getattr(args, "agent", "frontier") == "effinav"
            or detector_kind(args, has_ground_truth) == "vlm")


def asked_vlm(args: argparse.Namespace, has_ground_truth: bool = True) -> dict | None:
    """What answered this run's VLM questions, for its recording: ``vlm`` as given, the
    ``vlm_then`` a replay hands over to, and the model; None when the run asks no VLM. A
    recording keeps it so that the debugger can say which backend to hand a changed answer
    over to (``effinav inspect --change``)."""
    if not _asks_vlm(args, has_ground_truth):
        return None
    return {"vlm": vlm_spec(args), "vlm_then": getattr(args, "vlm_then", None),
            "vlm_model": getattr(args, "vlm_model", None)}


def vlm_spec(args: argparse.Namespace) -> str:
    """``--vlm`` as given, or the default: the oracle stand-in."""
    return getattr(args, "vlm", None) or "oracle"


def _backend(args: argparse.Namespace) -> str:
    """The backend ``--vlm`` names, spelt as the factory reads it."""
    from effinav.vlm.factory import backend_name

    return backend_name(vlm_spec(args))


def _is_oracle(args: argparse.Namespace) -> bool:
    """Whether --vlm names the offline ground-truth stand-in (``oracle`` or ``oracle:RATE``)."""
    return _backend(args) == "oracle"


def build_vlm(args: argparse.Namespace, room_lookup=None):
    """The ``--vlm`` backend; with ``--vlm-then`` a replay that hands over to that backend,
    which the ``--vlm-url/--vlm-model/--vlm-timeout`` options are for."""
    from effinav.vlm.factory import make_vlm

    options = {"url": getattr(args, "vlm_url", None), "model": getattr(args, "vlm_model", None),
               "timeout": getattr(args, "vlm_timeout", None)}
    then_spec = getattr(args, "vlm_then", None)
    if then_spec:
        answering = make_vlm(then_spec, **options)
        vlm = make_vlm(vlm_spec(args), then=answering)
    else:
        answering = vlm = make_vlm(vlm_spec(args), **options)
    if getattr(answering, "is_stand_in", False) and room_lookup is not None:
        answering.room_lookup = room_lookup
    return vlm


def answering_spec(args: argparse.Namespace) -> str:
    """The backend that reads the VLM options and answers live: ``--vlm-then`` when given
    (the replay before it reads a file only), else ``--vlm``."""
    return getattr(args, "vlm_then", None) or vlm_spec(args)


def _check_then(args: argparse.Namespace, has_ground_truth: bool) -> None:
    """``--vlm-then`` hands a replay over; with any other --vlm it would never be asked, and
    the stand-in cannot take over on real frames, which carry no ground truth."""
    then_spec = getattr(args, "vlm_then", None)
    if then_spec is None:
        return
    from effinav.vlm.factory import backend_name

    if _backend(args) != "replay":
        raise ValueError(f"--vlm-then {then_spec} takes over from --vlm replay:FILE when the "
                         f"file runs out; --vlm {vlm_spec(args)} never runs out")
    if backend_name(then_spec) == "replay":
        raise ValueError("--vlm-then: a replay cannot hand over to another replay; join the "
                         "two files into one")
    if backend_name(then_spec) == "oracle" and not has_ground_truth:
        raise ValueError("--vlm-then oracle answers from simulator ground truth, which real "
                         "frames do not have: hand over to a real VLM (openai, transformers)")
