"""``effinav run``: one episode end to end, a Rerun recording and a one-line JSON summary."""

from __future__ import annotations

import contextlib
import json
import shutil
import sys

from app.agent_setup import add_agent_args, build_agent, check_agent_args
from app.blueprint import episode_blueprint
from app.commands.common import (
    add_config_args,
    add_parser,
    add_run_output_args,
    recording_text,
    resolve_run_config,
    rounded,
)
from app.episode_setup import add_episode_args, build_episode
from app.logger import EpisodeLogger
from app.rerun_command import run_provenance
from app.runner import run_episode
from app.sinks import SinkOptions, add_sink_args, open_recording
from effinav.config import to_dict
from effinav.settings import RunConfig


def register(sub) -> None:
    parser = add_parser(
        sub, "run", "Run one episode and record it.",
        "effinav run --env sim --agent frontier --goal bed --seed 3 --json\n"
        "  effinav run --env kinect-playback --recording clip.mkv --agent frontier --json",
    )
    add_episode_args(parser)
    add_agent_args(parser)
    add_run_output_args(parser)
    add_sink_args(parser)
    add_config_args(parser)
    parser.set_defaults(handler=main)


VERDICTS = {True: "success", False: "failure", None: "outcome unknown (no ground truth)"}
"""The one-line verdict; a Kinect playback has no goal position, so neither success nor
failure is known there."""


def main(args) -> int:
    config = resolve_run_config(args)
    outcome = run_from_args(args, config, run_name=args.agent)
    if args.json:
        print(json.dumps(outcome.as_json()))
    else:
        print(f"{VERDICTS[outcome.success]}: {outcome.steps} steps, "
              f"SPL {rounded(outcome.spl, 3)}, {recording_text(outcome.recording)}")
    return exit_code(outcome)


def run_from_args(args, config: RunConfig, run_name: str):
    """Build the episode and the agent from ``args``, run it, record it; shared with demo."""
    setup = build_episode(args, config)
    check_agent_args(args, setup.has_ground_truth)
    agent = build_agent(args, config, room_lookup=setup.room_lookup,
                        has_ground_truth=setup.has_ground_truth)
    sinks = SinkOptions.from_args(args, default_name=f"{run_name}-{setup.recording_name}")
    try:
        outcome = run_recorded(setup, agent, config, run_name, sinks if sinks.any else None,
                               about=run_provenance(args, config, setup.has_ground_truth))
    finally:
        setup.env.close()  # a Kinect playback holds a worker process
    if outcome.stop_reason == "interrupted":
        print("interrupted: the episode was ended and marked interrupted", file=sys.stderr)
    return outcome


def run_recorded(setup, agent, config: RunConfig, run_name: str, sinks: SinkOptions | None,
                 on_step=None, about: dict | None = None):
    """Run one built episode, recording it to ``sinks`` (nothing when None); the one path
    from a setup to an outcome that ``effinav run``, demo and batch evaluation share.
    ``about`` (app.rerun_command.run_provenance) goes into the recording's episode info."""
    episode = setup.episode
    logger = None
    if sinks is not None:
        stream = open_recording(f"{run_name}/{episode.scene_id}/{episode.episode_id}", sinks,
                                blueprint=episode_blueprint())
        from effinav.sim.categories import CATEGORIES

        describe = getattr(setup, "describe", None)
        description = (describe(run_name, config) if describe is not None
                       else _description(run_name, setup, config))
        info = {"episode_id": episode.episode_id, "scene_id": episode.scene_id,
                "goal": episode.object_category, "agent": run_name, **(about or {}),
                "config": to_dict(config)}
        logger = EpisodeLogger(stream, category_names=list(CATEGORIES),
                               static=(description, info))
    try:
        outcome = run_episode(
            setup.env, agent, episode, goal=episode.object_category,
            episode_id=episode.episode_id, scene_id=episode.scene_id,
            max_steps=config.episode.max_steps, logger=logger, on_step=on_step,
        )
    except BaseException:
        if logger is not None:
            with contextlib.suppress(RuntimeError):  # the episode's own error is the news
                logger.close()
        raise
    outcome.recording = str(sinks.out) if sinks is not None and sinks.out else None
    if logger is not None:
        problem = _close_recording(logger, sinks)
        if problem:
            outcome.extra["recording_error"] = problem
            print(f"effinav: {problem}", file=sys.stderr)
    return outcome


def _close_recording(logger: EpisodeLogger, sinks: SinkOptions) -> str | None:
    """Flush the recording; what went wrong, if anything. Rerun writes the file on a thread
    and a failed write (a full disk) surfaces only here, after the episode has run: its
    result still stands, and the file holds the steps written before the failure."""
    try:
        logger.close()
        return None
    except RuntimeError as exc:
        where = f"the recording {sinks.out}" if sinks.out else "the recording"
        why = str(exc)
        if sinks.out is not None and sinks.out.parent.exists():
            free = shutil.disk_usage(sinks.out.parent).free
            why += f"; {free / 2**20:.1f} MiB free on its disk"
        return (f"{where} was cut short ({why}); the episode's result stands, and the "
                "steps written before the failure still replay")


def exit_code(outcome) -> int:
    """130 for an interrupted episode, 1 when its recording was cut short, else 0."""
    if outcome.stop_reason == "interrupted":
        return 130
    return 1 if outcome.extra.get("recording_error") else 0


def _description(run_name: str, setup, config: RunConfig) -> str:
    ep = setup.episode
    house = setup.house
    contents = (f" ({len(house.rooms)} rooms, {len(house.objects)} objects)"
                if house is not None else "")
    return (
        f"# EffiNav episode\n\n"
        f"* agent: **{run_name}**\n* goal: **{ep.object_category}**\n"
        f"* scene: `{ep.scene_id}`{contents}, episode `{ep.episode_id}`\n"
        f"* start: ({ep.start_pose.x:.2f}, {ep.start_pose.y:.2f}), geodesic distance "
        f"{ep.geodesic_distance:.2f} m\n* step limit: {config.episode.max_steps}\n"
    )
