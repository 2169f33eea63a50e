"""Episode files in Habitat's ObjectNav JSON schema (optionally gzipped).

A file holds ``episodes``, ``category_to_task_category_id``,
``category_to_scene_annotation_category_id`` and ``goals_by_category`` keyed
``"<basename of scene_id>_<category>"``; each episode keeps its goals there and an empty
``goals`` list, as in Habitat's released data. Habitat's split layout (a top file with no
episodes beside ``content/<scene>.json.gz`` files) is read too; we write single files.
GOAT-Bench scene files are recognised and read by effinav.episodes.goat. This module is the
only place (with habitat_frame and goat) that sees Habitat coordinates.
"""

from __future__ import annotations

import dataclasses
import gzip
import json
import math
import statistics
from collections import Counter
from pathlib import Path, PurePosixPath

from effinav.episodes.errors import EpisodeError, in_file, naming, reading_entry
from effinav.episodes.goat import episodes_from_goat, is_goat_document
from effinav.episodes.habitat_frame import (
    position_from_habitat,
    position_to_habitat,
    view_points_from_habitat,
    yaw_from_habitat,
    yaw_to_habitat,
)
from effinav.episodes.model import GoalInstance, ObjectNavEpisode, ViewPoint
from effinav.sim.categories import CATEGORY_INFO, category_index
from effinav.types import Pose


def goals_key(scene_id: str, category: str) -> str:
    """Habitat's key into ``goals_by_category`` (ObjectGoalNavEpisode.goals_key)."""
    return f"{PurePosixPath(scene_id).name}_{category}"


def category_ids(categories) -> dict[str, int]:
    """Task category ids: a vocabulary category keeps its index in effinav.sim.categories (so
    the six HM3D goals get Habitat's ids 0-5); others follow it in sorted order."""
    known = sorted((c for c in categories if c in CATEGORY_INFO), key=category_index)
    others = sorted(c for c in categories if c not in CATEGORY_INFO)
    ids = {c: category_index(c) for c in known}
    ids.update({c: len(CATEGORY_INFO) + i for i, c in enumerate(others)})
    return ids


def read_episodes(path) -> list[ObjectNavEpisode]:
    """All episodes of a file, of a Habitat split whose episodes live in ``content/`` beside
    the top file, or of a folder (its ``content/`` files if it has them, else its own).
    A GOAT-Bench file gives its object-goal subtasks as multi-goal episodes (see
    effinav.episodes.goat).

    Raises ValueError naming the episode and field when an episode is malformed, its category
    is not in the file's ``category_to_task_category_id``, or its goals are missing.
    """
    path = Path(path)
    if path.is_dir():
        folder = path / "content" if (path / "content").is_dir() else path
        documents = {p: _load(p) for p in _episode_files(folder)}
        known = {}
        if not documents:
            raise ValueError(f"{path}: no episode files (.json or .json.gz) in this folder")
    else:
        top = _load(path)
        documents = {path: top}
        content = path.parent / "content"
        if not top.get("episodes") and content.is_dir():
            documents = {p: _load(p) for p in _episode_files(content)}
        elif "episodes" not in top:
            raise ValueError(f"{path} is not an episode file: it has no 'episodes' list, and "
                             "no content/ folder of episode files lies beside it")
        known = top.get("category_to_task_category_id") or {}
    episodes = []
    for source, doc in documents.items():
        with in_file(source):
            episodes += _episodes_of(doc, known)
    return episodes


def _episodes_of(doc: dict, known: dict) -> list[ObjectNavEpisode]:
    """The episodes of one document; ``known`` are the top file's categories, for a split's
    content files that carry none."""
    if is_goat_document(doc):
        return episodes_from_goat(doc)
    categories = doc.get("category_to_task_category_id") or known
    with naming("goals_by_category"):
        goals_by_key = {}
        for key, goals in (doc.get("goals_by_category") or {}).items():
            with naming(f"goals_by_category[{key!r}]"):
                goals_by_key[key] = [_goal_from_habitat(g) for g in goals]
    episodes = []
    for number, raw in enumerate(doc.get("episodes", []), 1):
        with reading_entry(raw, number):
            episodes.append(_episode_from_habitat(raw, goals_by_key, categories))
    return episodes


def merge_episodes(sets: list[list[ObjectNavEpisode]]) -> list[ObjectNavEpisode]:
    """Several episode sets as one, each id prefixed with its set's place from 1 ("2-14" is
    episode 14 of the second set). Draws from the same houses number their episodes alike
    (``0`` .. ``56`` in each), and a run keys its results by scene and id, so without the
    prefix a pooled evaluation would mix up or drop episodes; the prefix also says which
    draw each came from.

    A file holds one goal list per scene and category (Habitat's ``goals_by_category``), but
    the maker samples each goal's view points with the draw's seed, so two draws list the
    same goal with other view points: the merged goal keeps them all, in order, each once
    (they are all reachable places within the success distance). Success in the built-in
    simulator goes by the footprint, not the view points, so no score changes."""
    if len(sets) < 2:
        raise ValueError(f"merging needs at least two episode sets, got {len(sets)}")
    def key(episode: ObjectNavEpisode, goal: GoalInstance) -> tuple[str, str, int]:
        return episode.scene_id, goal.object_category, goal.object_id  # the whole scene id

    view_points: dict[tuple[str, str, int], list[ViewPoint]] = {}
    for episodes in sets:
        for episode in episodes:
            for goal in episode.goals:
                pooled = view_points.setdefault(key(episode, goal), [])
                pooled += [vp for vp in goal.view_points if vp not in pooled]

    def pooled_goal(episode: ObjectNavEpisode, goal: GoalInstance) -> GoalInstance:
        return dataclasses.replace(goal, view_points=tuple(view_points[key(episode, goal)]))

    return [dataclasses.replace(episode, episode_id=f"{k}-{episode.episode_id}",
                                goals=[pooled_goal(episode, g) for g in episode.goals])
            for k, episodes in enumerate(sets, start=1) for episode in episodes]


def write_episodes(path, episodes: list[ObjectNavEpisode]) -> None:
    """Write episodes to one Habitat-schema file, gzipped when the name ends in ``.gz``.

    Raises ValueError when two
    episodes need the same ``goals_by_category`` key with different goals (two scene ids
    sharing a basename): write those to separate files.
    """
    goals_by_key: dict[str, list[dict]] = {}
    owner: dict[str, tuple[ObjectNavEpisode, list[GoalInstance]]] = {}
    for episode in episodes:
        for category in episode.goal_categories:
            key = goals_key(episode.scene_id, category)
            goals = episode.goals_of(category)
            if key in owner:
                other, other_goals = owner[key]
                if other_goals != goals:
                    raise ValueError(
                        f"episodes {other.episode_id!r} (scene {other.scene_id!r}) and "
                        f"{episode.episode_id!r} (scene {episode.scene_id!r}) both need "
                        f"goals_by_category[{key!r}] with different goals; write them to "
                        "separate files"
                    )
                continue
            owner[key] = (episode, goals)
            goals_by_key[key] = [_goal_to_habitat(g) for g in goals]
    ids = category_ids({c for e in episodes for c in e.goal_categories})
    document = {
        "episodes": [_episode_to_habitat(e) for e in episodes],
        "category_to_task_category_id": ids,
        "category_to_scene_annotation_category_id": dict(ids),
        "goals_by_category": goals_by_key,
    }
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(document)
    if path.name.endswith(".gz"):
        with gzip.open(path, "wt", encoding="utf-8") as f:
            f.write(text)
    else:
        path.write_text(text, encoding="utf-8")


def episodes_info(path) -> dict:
    """``{"episodes": N, "scenes": {scene_id: count}, "categories": {category: count},
    "geodesic_distance": spread, "geodesic_to_euclid_ratio": spread}``, each spread
    ``{"min", "median", "max"}`` or None when no episode has the value: enough to see how hard
    a set is beside another (a Habitat split, say).

    The ratio is the one the episode maker recorded (effinav.episodes.straightness: the
    straight leg to the success region), else the ``info`` geodesic over Euclidean distance as
    Habitat's files give them (the straight leg to the goal object's centre, so lower).
    """
    episodes = read_episodes(path)
    return {
        "episodes": len(episodes),
        "scenes": dict(Counter(e.scene_id for e in episodes)),
        "categories": dict(Counter(e.object_category for e in episodes)),
        "geodesic_distance": _spread([e.geodesic_distance for e in episodes]),
        "geodesic_to_euclid_ratio": _spread([r for e in episodes if (r := _ratio(e)) is not None]),
    }


def _ratio(episode: ObjectNavEpisode) -> float | None:
    recorded = episode.info.get("geodesic_to_euclid_ratio")
    if recorded is not None:
        return float(recorded)
    euclidean = episode.info.get("euclidean_distance")
    if not euclidean or not math.isfinite(episode.geodesic_distance):
        return None
    return episode.geodesic_distance / float(euclidean)


def _spread(values: list[float]) -> dict | None:
    values = [v for v in values if math.isfinite(v)]
    if not values:
        return None
    return {"min": min(values), "median": statistics.median(values), "max": max(values)}


def _episode_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.name.endswith((".json", ".json.gz")))


def _load(path: Path) -> dict:
    """One episode document; ValueError naming the file when it is not one (not JSON, a torn
    gzip, no ``episodes`` list), rather than a decoder's traceback."""
    with path.open("rb") as f:
        gzipped = f.read(2) == b"\x1f\x8b"
    opener = gzip.open if gzipped else open
    try:
        with opener(path, "rt", encoding="utf-8") as f:
            doc = json.load(f)
    except (json.JSONDecodeError, UnicodeDecodeError, EOFError, OSError) as exc:
        what = "gzipped JSON" if gzipped else "JSON"
        raise ValueError(f"{path} is not an episode file: not valid {what} ({exc})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("episodes", []), list):
        raise ValueError(f"{path} is not an episode file: expected a JSON object with an "
                         "'episodes' list")
    return doc


def _field(raw: dict, name: str, episode_id: str):
    if name not in raw:
        raise EpisodeError(f"episode {episode_id!r}: field {name!r} is missing")
    return raw[name]


def _episode_from_habitat(raw: dict, goals_by_key: dict, categories: dict) -> ObjectNavEpisode:
    episode_id = str(raw["episode_id"])  # results are keyed by it: it cannot be made up
    scene_id = _field(raw, "scene_id", episode_id)
    category = _field(raw, "object_category", episode_id)
    info = dict(raw.get("info") or {})
    if "geodesic_distance" not in info:
        raise EpisodeError(f"episode {episode_id!r}: field 'info.geodesic_distance' is missing")
    geodesic = float(info.pop("geodesic_distance"))
    goal_categories = list(info.pop("goal_categories", None) or [category])
    for c in goal_categories:
        if categories and c not in categories:
            raise EpisodeError(
                f"episode {episode_id!r}: object_category {c!r} is not one of the file's "
                f"categories {sorted(categories)}"
            )
    if raw.get("goals"):
        goals = [_goal_from_habitat(g) for g in raw["goals"]]
    else:
        goals = []
        for c in goal_categories:
            key = goals_key(scene_id, c)
            if key not in goals_by_key:
                raise EpisodeError(
                    f"episode {episode_id!r}: field 'goals' is empty and goals_by_category has "
                    f"no key {key!r}"
                )
            goals += goals_by_key[key]
    try:
        x, y, height = position_from_habitat(_field(raw, "start_position", episode_id))
        yaw = yaw_from_habitat(_field(raw, "start_rotation", episode_id))
    except (TypeError, ValueError) as exc:
        raise EpisodeError(
            f"episode {episode_id!r}: bad start_position/start_rotation: {exc}"
        ) from exc
    return ObjectNavEpisode(
        episode_id=episode_id,
        scene_id=scene_id,
        start_pose=Pose(x, y, yaw),
        object_category=category,
        geodesic_distance=geodesic,
        goals=goals,
        info=info,
        goal_categories=goal_categories,
        start_height=height,
        scene_dataset_config=raw.get("scene_dataset_config") or "",
    )


def _episode_to_habitat(episode: ObjectNavEpisode) -> dict:
    pose = episode.start_pose
    info = {**episode.info, "geodesic_distance": float(episode.geodesic_distance)}
    if episode.goal_categories != [episode.object_category]:
        info["goal_categories"] = list(episode.goal_categories)
    return {
        "episode_id": episode.episode_id,
        "scene_id": episode.scene_id,
        "scene_dataset_config": episode.scene_dataset_config,
        "additional_obj_config_paths": [],
        "start_position": position_to_habitat((pose.x, pose.y, episode.start_height)),
        "start_rotation": yaw_to_habitat(pose.yaw),
        "info": info,
        "goals": [],
        "start_room": None,
        "shortest_paths": None,
        "object_category": episode.object_category,
    }


def _goal_from_habitat(raw: dict) -> GoalInstance:
    view_points = view_points_from_habitat(raw)
    return GoalInstance(
        object_id=int(raw["object_id"]),
        object_category=raw["object_category"],
        position=position_from_habitat(raw["position"]),
        view_points=tuple(view_points),
        object_name=raw.get("object_name") or "",
    )


def _goal_to_habitat(goal: GoalInstance) -> dict:
    return {
        "position": position_to_habitat(goal.position),
        "radius": None,
        "object_id": int(goal.object_id),
        "object_name": goal.object_name,
        "object_name_id": None,
        "object_category": goal.object_category,
        "room_id": None,
        "room_name": None,
        "view_points": [
            {
                "agent_state": {
                    "position": position_to_habitat((vp.pose.x, vp.pose.y, vp.floor_height)),
                    "rotation": yaw_to_habitat(vp.pose.yaw),
                },
                "iou": vp.iou,
            }
            for vp in goal.view_points
        ],
    }
