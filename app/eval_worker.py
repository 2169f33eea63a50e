"""One episode of a batch evaluation, as a worker process (or a Ray task) runs it.

``evaluate_episode`` builds everything from scratch (scene, env, agent, VLM client), runs the
episode through the same path as ``effinav run`` (app.commands.run.run_recorded), gathers the
failure evidence with an on_step hook, and returns the result line. It never raises: an
exception becomes an error line (cause Others) so that one bad episode cannot stop a run.
"""

from __future__ import annotations

import argparse
import os
import time
import traceback
import zlib
from dataclasses import dataclass
from pathlib import Path

from effinav.episodes.model import ObjectNavEpisode
from effinav.eval.evidence import EpisodeEvidence, EvidenceCollector
from effinav.eval.failures import classify_failure
from effinav.settings import RunConfig

RECORD_MODES = ("none", "failures", "all")


@dataclass(frozen=True)
class EvalOptions:
    """What every episode of a run shares; small and picklable, sent with each task."""

    agent: str
    vlm: str
    vlm_url: str | None
    vlm_model: str | None
    vlm_timeout: float | None
    seed: int
    """Base seed of the random agent (mixed with the episode's key)."""
    config: RunConfig
    detector: str = "auto"
    """``--detector``: auto (ground truth in the simulator), gt, vlm or none."""
    segmenter: str | None = None
    """``--segmenter`` of the VLM detector (None: its default)."""
    vlm_then: str | None = None
    """``--vlm-then``: the backend a replay hands over to."""
    houses: str | None = None
    assets: str | None = None
    episodes_file: str | None = None
    """The episode file, absolute, for the command each recording keeps to run its episode
    again."""
    record: str = "none"
    """none | failures | all: which episodes keep their Rerun recording."""
    recordings_dir: str | None = None
    run_name: str = "eval"


def evaluate_episode(episode: ObjectNavEpisode, options: EvalOptions) -> dict:
    """The result line of one episode (see effinav.eval.results)."""
    t0 = time.perf_counter()
    recording = Recording.of(episode, options)
    try:
        line = _run(episode, options, recording)
    except Exception as exc:  # any failure of one episode becomes that episode's error line
        line = error_line(episode, f"{type(exc).__name__}: {exc}", options,
                          traceback.format_exc(limit=-3))
        line["recording"] = recording.keep() if recording is not None else None
    line["wall_s"] = round(time.perf_counter() - t0, 3)
    return line


def episode_command(episode: ObjectNavEpisode, options: EvalOptions) -> list[str] | None:
    """The ``effinav run`` command that runs ``episode`` alone as this evaluation runs it
    (app.rerun_command): each result line and each recording keeps it. None without the
    episode file to name (options built by hand)."""
    from app.agent_setup import asked_vlm
    from app.rerun_command import rerun_command

    if options.episodes_file is None:
        return None
    agent_args = _agent_args(episode, options)
    return rerun_command(_run_args(episode, options, agent_args), options.config,
                         asked_vlm(agent_args) is not None)


def error_line(episode: ObjectNavEpisode, error: str, options: EvalOptions | None = None,
               where: str = "") -> dict:
    """The line of an episode that raised or whose worker died: a failure, cause Others;
    with ``options``, the command that runs the episode alone (to see it fail again)."""
    evidence = EpisodeEvidence(goal=episode.object_category, success=False,
                               stop_reason="error", error=error)
    cause, detail = classify_failure(evidence)
    return {
        "episode_id": episode.episode_id, "scene_id": episode.scene_id,
        "goal": episode.object_category, "success": False, "spl": 0.0, "steps": 0,
        "path_length": 0.0, "geodesic_distance": episode.geodesic_distance, "collisions": 0,
        "distance_to_goal": None, "stop_reason": "error", "failure": cause,
        "failure_detail": detail, "vlm_calls": None, "recording": None, "error": error,
        "traceback": where or None, "evidence": evidence.as_json(),
        "command": episode_command(episode, options) if options is not None else None,
    }


@dataclass(frozen=True)
class Recording:
    """An episode's recording: written under a hidden temporary name, renamed to its final
    name only when kept, so a folder never holds half-written or unwanted recordings."""

    final: Path
    temporary: Path

    @classmethod
    def of(cls, episode: ObjectNavEpisode, options: EvalOptions) -> Recording | None:
        if options.record == "none":
            return None
        from app.sinks import safe_name

        name = safe_name(f"{options.run_name}-{episode.scene_id}-{episode.episode_id}")
        folder = Path(options.recordings_dir)
        return cls(folder / f"{name}.rrd", folder / f".{name}.{os.getpid()}.tmp.rrd")

    def keep(self) -> str | None:
        """Give the recording its final name; None when nothing was written."""
        if not self.temporary.exists():
            return None
        os.replace(self.temporary, self.final)
        return str(self.final)

    def discard(self) -> None:
        self.temporary.unlink(missing_ok=True)


def _run(episode: ObjectNavEpisode, options: EvalOptions, recording: Recording | None) -> dict:
    from app.agent_setup import asked_vlm, build_agent
    from app.commands.run import run_recorded
    from app.episode_setup import stored_episode_setup
    from app.sinks import SinkOptions

    config = options.config
    setup = stored_episode_setup(episode, options.houses, options.assets, config)
    agent_args = _agent_args(episode, options)
    agent = build_agent(agent_args, config, room_lookup=setup.room_lookup)
    collector = EvidenceCollector(episode.object_category, config.gt_detector,
                                  distance_fn=setup.env.distance_to_goal)
    sinks = SinkOptions(out=recording.temporary) if recording is not None else None
    about = {"vlm": asked_vlm(agent_args), "command": episode_command(episode, options)}
    outcome = run_recorded(setup, agent, config, options.run_name, sinks, on_step=collector,
                           about=about)
    evidence = collector.finish(outcome.success, outcome.stop_reason)
    cause, detail = classify_failure(evidence)
    kept = None
    if recording is not None:
        if options.record == "all" or not outcome.success:
            kept = recording.keep()
        else:
            recording.discard()
    line = outcome.as_json()
    line.update(recording=kept, failure=cause, failure_detail=detail,
                vlm_calls=getattr(agent, "vlm_calls", None), error=None,
                evidence=evidence.as_json(), command=about["command"])
    return line


def _run_args(episode: ObjectNavEpisode, options: EvalOptions,
              agent_args: argparse.Namespace) -> argparse.Namespace:
    """The flags of ``effinav run`` that run this one episode as the evaluation did, for the
    command its recording keeps (app.rerun_command); ``--seed`` seeds the random agent only."""
    return argparse.Namespace(**{
        **vars(agent_args), "episodes": options.episodes_file, "scene_id": episode.scene_id,
        "episode_id": episode.episode_id, "houses": options.houses, "assets": options.assets,
        "seed": agent_args.seed if options.agent == "random" else None})


def _agent_args(episode: ObjectNavEpisode, options: EvalOptions) -> argparse.Namespace:
    """What build_agent reads; the random agent's seed depends on the episode, not on which
    worker happens to run it, so a rerun of one episode walks the same walk."""
    key = f"{options.seed}:{episode.scene_id}:{episode.episode_id}"
    return argparse.Namespace(agent=options.agent, seed=zlib.crc32(key.encode()),
                              vlm=options.vlm, vlm_url=options.vlm_url,
                              vlm_model=options.vlm_model, vlm_timeout=options.vlm_timeout,
                              detector=options.detector, segmenter=options.segmenter,
                              vlm_then=options.vlm_then)
