"""GOAT-Bench episode files, read as multi-goal ObjectNav episodes.

A GOAT-Bench scene file holds ``episodes`` and ``goals``. Each episode lists its subtasks in
``tasks`` as ``[category, goal_type, ...]`` where ``goal_type`` is ``object`` (find any
instance of the category), ``description`` (a language goal naming one instance) or
``image`` (a picture of one instance); ``goals`` maps ``"<scene basename>_<category>"`` to the
category's instances, in Habitat's ObjectNav goal schema except that ``object_id`` is a name
such as ``"microwave_238"``.

EffiNav navigates to object categories, so only the ``object`` subtasks are kept, in the
file's order and with their repeats (GOAT asks for the same category again later in an
episode to test memory). ``info["goat_task_indices"]`` says where each came from in
``tasks`` and ``info["goat_categories"]`` keeps GOAT's own names. Category names are mapped
to effinav's vocabulary where it has them ("picture" -> "painting"); GOAT's categories are
open-vocabulary, so an unknown name ("island", "shower dial") is kept as it is and reaches
the detector verbatim. An episode without object subtasks is skipped.

GOAT files give no geodesic distance (the benchmark measures each subtask in the simulator
as it starts), so ``geodesic_distance`` is NaN: unknown, never a made-up number.
"""

from __future__ import annotations

import math
import re
from pathlib import PurePosixPath

from effinav.episodes.errors import EpisodeError, reading_entry
from effinav.episodes.habitat_frame import (
    position_from_habitat,
    view_points_from_habitat,
    yaw_from_habitat,
)
from effinav.episodes.model import GoalInstance, ObjectNavEpisode
from effinav.sim.categories import canonical_category
from effinav.types import Pose

OBJECT_GOAL = "object"
"""The ``goal_type`` of a GOAT subtask that is a plain object category."""


def is_goat_document(document: dict) -> bool:
    """True for a GOAT-Bench scene file: goals under ``goals`` (not ObjectNav's
    ``goals_by_category``) and episodes with ``tasks``."""
    episodes = document.get("episodes") or []
    return (isinstance(document.get("goals"), dict) and "goals_by_category" not in document
            and any(isinstance(e, dict) and "tasks" in e for e in episodes))


def goat_category(name: str) -> str:
    """effinav's name for a GOAT category, or the name itself when the vocabulary lacks it."""
    try:
        return canonical_category(name)
    except ValueError:
        return name


def episodes_from_goat(document: dict) -> list[ObjectNavEpisode]:
    """The episodes of a GOAT-Bench scene file with at least one object subtask.

    Raises ValueError naming the episode and field when a subtask is malformed or a category
    asked for has no entry in ``goals``.
    """
    episodes = []
    for number, raw in enumerate(document["episodes"], 1):
        with reading_entry(raw, number, kind="GOAT episode"):
            episode = _episode_from_goat(raw, document["goals"])
        if episode is not None:
            episodes.append(episode)
    return episodes


def _episode_from_goat(raw: dict, goals: dict) -> ObjectNavEpisode | None:
    episode_id = str(raw["episode_id"])  # results are keyed by it: it cannot be made up
    for name in ("scene_id", "tasks", "start_position", "start_rotation"):
        if name not in raw:
            raise EpisodeError(f"GOAT episode {episode_id!r}: field {name!r} is missing")
    indices, names = [], []
    for index, task in enumerate(raw["tasks"]):
        if not isinstance(task, (list, tuple)) or len(task) < 2:
            raise EpisodeError(
                f"GOAT episode {episode_id!r}: tasks[{index}] is {task!r}, expected "
                "[category, goal_type, ...]"
            )
        if task[1] == OBJECT_GOAL:
            indices.append(index)
            names.append(str(task[0]))
    if not names:
        return None
    scene_id = raw["scene_id"]
    instances = []
    for name in dict.fromkeys(names):
        # Habitat's goals_key, spelled out: habitat_files imports this module.
        key = f"{PurePosixPath(scene_id).name}_{name}"
        if key not in goals:
            raise EpisodeError(f"GOAT episode {episode_id!r}: goals has no key {key!r}")
        instances += [_goal_from_goat(g, goat_category(name), episode_id) for g in goals[key]]
    try:
        x, y, height = position_from_habitat(raw["start_position"])
        yaw = yaw_from_habitat(raw["start_rotation"])
    except (TypeError, ValueError) as exc:
        raise EpisodeError(
            f"GOAT episode {episode_id!r}: bad start_position/start_rotation: {exc}"
        ) from exc
    categories = [goat_category(n) for n in names]
    return ObjectNavEpisode(
        episode_id=episode_id,
        scene_id=scene_id,
        start_pose=Pose(x, y, yaw),
        object_category=categories[0],
        geodesic_distance=math.nan,
        goals=instances,
        info={"goat_task_indices": indices, "goat_categories": names},
        goal_categories=categories,
        start_height=height,
        scene_dataset_config=raw.get("scene_dataset_config") or "",
    )


def _goal_from_goat(raw: dict, category: str, episode_id: str) -> GoalInstance:
    """One instance; its numeric id is the number ending GOAT's ``object_id`` name."""
    name = str(raw.get("object_id", ""))
    number = re.search(r"(\d+)$", name)
    if number is None:
        raise EpisodeError(
            f"GOAT episode {episode_id!r}: goal object_id {name!r} does not end in a number"
        )
    view_points = view_points_from_habitat(raw)
    return GoalInstance(
        object_id=int(number.group(1)),
        object_category=category,
        position=position_from_habitat(raw["position"]),
        view_points=tuple(view_points),
        object_name=name,
    )
