"""The ``effinav run`` command that runs a recorded episode again, kept in its recording.

A recording says what happened; to ask "what if" the debugger must also say how to get it
again: the episode, the agent, its VLM and detector, and every setting. Each recording keeps
that command in ``episode/info`` (``command``). It is built from the parsed flags, not copied
from the shell, so an episode that an evaluation ran (whose command was ``effinav eval``) gets
a command of its own; files are named by absolute path, and the settings travel as ``--set``
flags (each one that differs from the default), so it needs neither the working directory
nor the ``--config`` file it was run with. ``effinav inspect`` prints it, and with
``--answers`` the same command asking a replay file instead.
"""

from __future__ import annotations

import argparse
import json
import os

from effinav.config import to_dict
from effinav.eval.run_setup import config_differences
from effinav.settings import RunConfig
from effinav.vlm.factory import backend_name

FLAGS = (
    ("env", "--env"), ("goal", "--goal"), ("goals", "--goals"), ("seed", "--seed"),
    ("rooms", "--rooms"), ("houses", "--houses"), ("assets", "--assets"),
    ("house_index", "--house-index"), ("episodes", "--episodes"), ("scene_id", "--scene-id"),
    ("episode_id", "--episode-id"), ("recording", "--recording"),
    ("camera_height", "--camera-height"), ("scenes_dir", "--scenes-dir"),
    ("agent", "--agent"), ("vlm", "--vlm"), ("vlm_then", "--vlm-then"),
    ("vlm_url", "--vlm-url"), ("vlm_model", "--vlm-model"), ("vlm_timeout", "--vlm-timeout"),
    ("detector", "--detector"), ("segmenter", "--segmenter"),
)
"""(attribute of the parsed flags, flag of ``effinav run``), in the order written."""
PATHS = {"houses", "assets", "episodes", "recording", "scenes_dir"}
ASKING = {"vlm", "vlm_then", "vlm_url", "vlm_model", "vlm_timeout"}
"""Flags of a run that asks a VLM; ``effinav run`` refuses them where none is asked."""
VLM_FLAGS = {"--vlm", "--vlm-then"}
"""What a replay of the recorded answers puts in place of the recorded VLM."""


def rerun_command(args: argparse.Namespace, config: RunConfig, asks_vlm: bool) -> list[str]:
    """``effinav run`` with the flags of ``args`` that are given (the VLM's only where the
    run asks one: ``asks_vlm``) and the settings of ``config`` that differ from the defaults
    (``--max-steps`` is among them)."""
    command = ["effinav", "run"]
    for name, flag in FLAGS:
        value = getattr(args, name, None)
        if (value is None or (name == "detector" and value == "auto")
                or (name in ASKING and not asks_vlm)):
            continue
        if name in PATHS or (name == "vlm_model" and os.path.exists(value)):
            value = os.path.abspath(value)  # a local model's folder is a path too
        elif name == "vlm" and backend_name(value) == "replay":
            value = "replay:" + os.path.abspath(value.split(":", 1)[1])
        command += [flag, str(value)]
    return command + setting_flags(config)


def setting_flags(config: RunConfig) -> list[str]:
    """``--set section.key=value`` for every setting of ``config`` that is not the default;
    the values are JSON, which ``--set`` reads (as YAML) back to the same value."""
    flags = []
    for key, _, value in config_differences(to_dict(RunConfig()), to_dict(config)):
        flags += ["--set", f"{key}={json.dumps(value)}"]
    return flags


def asking_replay(command: list[str], replay_file: str, then: str | None,
                  out: str) -> list[str]:
    """``command`` with its VLM replaced by the replay file ``replay_file`` (handing over to
    ``then`` when given) and its recording written to ``out``."""
    kept, skip = [], False
    for word in command:
        if skip:
            skip = False
        elif word in VLM_FLAGS:
            skip = True
        else:
            kept.append(word)
    kept += ["--vlm", "replay:" + os.path.abspath(replay_file)]
    if then:
        kept += ["--vlm-then", then]
    return kept + ["--out", os.path.abspath(out)]


def run_provenance(args: argparse.Namespace, config: RunConfig, has_ground_truth: bool = True,
                   rerunnable: bool = True) -> dict:
    """What a recording's ``episode/info`` says of how its run was made: the VLM that
    answered it (``vlm``, app.agent_setup.asked_vlm) and the command that runs it again
    (``command``; None for a run that cannot be run again, a live robot's)."""
    from app.agent_setup import asked_vlm

    vlm = asked_vlm(args, has_ground_truth)
    command = rerun_command(args, config, vlm is not None) if rerunnable else None
    return {"vlm": vlm, "command": command}
