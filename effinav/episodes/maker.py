"""Making ObjectNav episodes from houses, reproducibly.

An episode starts on a free cell of the house's largest navigable component, facing a random
direction, and asks for a category whose success region (the free cells within
``success_distance`` of an instance's footprint) is reachable from there, at a geodesic
distance inside ``geodesic_band``. Each house draws from its own random stream seeded by
``(seed, crc32(scene_id))``, so a house's episodes do not change when other houses are added.

A category is usable only if some instance's success region can be reached *inside the room
the instance stands in*: the success rule is Euclidean, so without this an object sealed off
behind a wall would still make episodes, won by stopping on the other side of the wall. Once
usable, every instance's whole success region counts, for L* as for success.

An instance must also be *visible*: rendered from a few cells of its success region, facing
it, some frame must show enough of it for a detector (effinav.episodes.visibility). Hidden
instances are left out of the goals. With ``hidden_start`` a start is kept only if the goal is
*not* in view from it: the ground-truth detector reports no instance during a 360-degree spin
there (other draws are tried, up to ``START_DRAWS``), so every episode needs exploring.

With ``min_path_ratio`` (Habitat's ObjectNav value is 1.05) near-straight-line episodes are
mostly rejected as Habitat's generator rejects them (effinav.episodes.straightness): an episode
whose drive is less than that many times the straight-line distance to its success region is
kept only with Habitat's probability, else another is drawn (up to ``MAX_DRAWS``). Every
episode records its ratio as ``info["geodesic_to_euclid_ratio"]``.

``info`` holds Habitat's ``euclidean_distance`` (as Habitat measures it: from the start, on the
floor, to the centre of the instance nearest by geodesic) and ``closest_goal_object_id`` (that
instance).
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from effinav.episodes.model import GoalInstance, ObjectNavEpisode, ViewPoint
from effinav.episodes.scenes import generated_scene_id, procthor_scene_id
from effinav.episodes.straightness import keep_probability
from effinav.episodes.visibility import HouseRenders, StartSpinCheck, VisibilityCheck
from effinav.sim.categories import GENERIC_CATEGORY, canonical_category
from effinav.sim.house import House, HouseObject
from effinav.sim.navgrid import (
    GoalField,
    NavGrid,
    goal_cells,
    goal_field,
    largest_component,
    navigable_grid,
    room_cells,
)
from effinav.sim.taut_path import taut_length
from effinav.types import Pose


@dataclass
class _Target:
    """One category of one house, ready to draw starts from."""

    category: str
    objects: list[HouseObject]
    goals: list[GoalInstance]
    instance_cells: list[np.ndarray]
    starts: np.ndarray
    """Flat indices of the cells a start may be drawn from."""
    field: GoalField
    """Distances and shortest paths to the union of the instances' success regions."""
    success_cells: np.ndarray
    """(N, 2) row and col of every cell of that union."""


START_DRAWS = 30
"""Draws (category and start) tried per episode when the goal must be hidden from the start."""

MAX_DRAWS = 200
"""Draws tried per episode in all; only the straight-line test rejects this many (it is cheap;
the hidden-start spin is not, so it still stops after ``START_DRAWS`` spins)."""


def make_episodes(
    houses: Iterable[tuple[str, House]],
    per_house: int,
    seed: int,
    geodesic_band: tuple[float, float] = (1.0, 30.0),
    categories: Sequence[str] | None = None,
    success_distance: float = 1.0,
    resolution: float = 0.05,
    body_radius: float = 0.18,
    view_points_per_goal: int = 4,
    require_visible: bool = True,
    hidden_start: bool = False,
    min_path_ratio: float | None = None,
) -> list[ObjectNavEpisode]:
    """Up to ``per_house`` episodes for each ``(scene_id, house)``, ids ``"0", "1", ...``.

    ``categories`` limits the goal categories (default: every category in the house but the
    generic ``"object"``); a house with no usable category gives no episodes. The category of
    each episode is drawn uniformly among the usable ones, then the start uniformly among its
    cells in the band. ``require_visible`` drops goal instances no camera can see;
    ``hidden_start`` keeps only starts the goal cannot be seen from and ``min_path_ratio``
    rejects most near-straight-line episodes (see the module docstring; a house where the draws
    find no episode that passes gives fewer episodes).
    """
    categories = _goal_categories(categories)
    low, high = geodesic_band
    if not 0 <= low <= high:
        raise ValueError(f"geodesic_band must satisfy 0 <= min <= max, got {geodesic_band}")
    if per_house < 0:
        raise ValueError(f"per_house must be >= 0, got {per_house}")
    if min_path_ratio is not None and not min_path_ratio >= 1.0:
        raise ValueError(f"min_path_ratio must be >= 1 (a drive is never shorter than the "
                         f"straight line), got {min_path_ratio}")
    episodes: list[ObjectNavEpisode] = []
    for scene_id, house in houses:
        rng = np.random.default_rng([int(seed), zlib.crc32(scene_id.encode())])
        navgrid = navigable_grid(house, resolution, body_radius)
        reachable = largest_component(navgrid.free)
        present = house.categories() - {GENERIC_CATEGORY}
        wanted = sorted(present if categories is None else set(categories))
        renders = HouseRenders(house)
        visible = VisibilityCheck(renders) if require_visible else None
        in_view = StartSpinCheck(renders) if hidden_start else None
        targets = [
            t for c in wanted
            if (t := _target(navgrid, reachable, house, c, geodesic_band, success_distance,
                             view_points_per_goal, rng, visible)) is not None
        ]
        for _ in range(per_house if targets else 0):
            episode = _draw(str(len(episodes)), scene_id, navgrid, targets, rng, in_view,
                            min_path_ratio)
            if episode is not None:
                episodes.append(episode)
    return episodes


def _draw(
    episode_id: str, scene_id: str, navgrid: NavGrid, targets: Sequence[_Target],
    rng: np.random.Generator, in_view: StartSpinCheck | None, min_path_ratio: float | None,
) -> ObjectNavEpisode | None:
    """One episode that passes the straight-line test and the hidden-start spin where they
    are asked for, or None when the draws run out. Without them the first draw is taken and no
    further random numbers are used, so files made before the tests existed come out the same."""
    spins = 0
    for _ in range(MAX_DRAWS):
        target = targets[int(rng.integers(len(targets)))]
        episode = _episode(episode_id, scene_id, navgrid, target, rng)
        ratio = episode.info["geodesic_to_euclid_ratio"]
        if (min_path_ratio is not None and ratio < min_path_ratio
                and rng.random() > keep_probability(ratio, min_path_ratio)):
            continue
        if in_view is None:
            return episode
        if not in_view(episode.start_pose, episode.object_category):
            episode.info["goal_hidden_from_start"] = True
            return episode
        spins += 1
        if spins == START_DRAWS:
            return None
    return None


def make_episodes_for_generated(
    seeds: int | Iterable[int],
    per_house: int,
    seed: int,
    num_rooms: int | None = None,
    categories: Sequence[str] | None = None,
    **options,
) -> list[ObjectNavEpisode]:
    """Episodes in procedurally generated houses: ``seeds`` is a count (houses 0..n-1) or the
    house seeds. Given ``categories`` are required of every house and are the only goals; the
    generator arguments go into each episode's ``info["generator"]`` so the house can be
    rebuilt (effinav.episodes.scenes.resolve_scene). ``options`` go to :func:`make_episodes`."""
    from effinav.sim.procedural import generate_house

    categories = _goal_categories(categories)
    house_seeds = range(seeds) if isinstance(seeds, int) else [int(s) for s in seeds]
    generator = {"num_rooms": num_rooms, "required_categories": tuple(categories or ())}
    houses = ((generated_scene_id(s), generate_house(s, **generator)) for s in house_seeds)
    episodes = make_episodes(houses, per_house, seed, categories=categories, **options)
    for episode in episodes:
        episode.info["generator"] = {**generator, "required_categories": list(categories or ())}
    return episodes


def make_episodes_for_procthor(
    houses_path,
    assets_path,
    per_house: int,
    seed: int,
    indices: Iterable[int] | None = None,
    categories: Sequence[str] | None = None,
    **options,
) -> list[ObjectNavEpisode]:
    """Episodes in the houses of a ProcTHOR file (all, or those at ``indices``), scene ids
    ``procthor/<file name>/<index>``; the asset database gives the object sizes. ``options``
    go to :func:`make_episodes`."""
    from effinav.sim.procthor import (
        house_from_procthor,
        load_asset_sizes,
        load_asset_types,
        read_procthor_houses,
    )

    sizes, types = load_asset_sizes(assets_path), load_asset_types(assets_path)
    wanted = None if indices is None else {int(i) for i in indices}
    stem = Path(houses_path).name.split(".")[0]
    found: set[int] = set()

    def houses():
        for index, data in enumerate(read_procthor_houses(houses_path)):
            if wanted is None or index in wanted:
                found.add(index)
                house = house_from_procthor(data, sizes, f"{stem}-{index}", asset_types=types)
                yield procthor_scene_id(houses_path, index), house

    episodes = make_episodes(houses(), per_house, seed, categories=categories, **options)
    missing = sorted((wanted or set()) - found)
    if missing:
        raise ValueError(f"{houses_path}: no house at indices {missing} ({len(found)} read)")
    return episodes


START_CLEARANCE = 0.15
"""Extra clearance (metres, beyond the body radius) a start cell must have: the grid lets the
body squeeze through slots one cell wider than itself, but a robot turning in 30 degree steps
cannot start inside one."""


def roomy(reachable: np.ndarray, resolution: float) -> np.ndarray:
    """The reachable cells at least START_CLEARANCE farther from any obstacle than the body
    radius already keeps them."""
    radius = int(round(START_CLEARANCE / resolution))
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
    eroded = cv2.erode(reachable.astype(np.uint8), kernel, borderValue=0).astype(bool)
    return eroded if eroded.any() else reachable


def _goal_categories(categories: Sequence[str] | None) -> list[str] | None:
    """Vocabulary names of the requested categories (aliases accepted), or None for all.
    Raises ValueError naming an unknown category or the generic one, which is never a goal."""
    if categories is None:
        return None
    names = [canonical_category(c) for c in categories]
    if GENERIC_CATEGORY in names:
        raise ValueError(f"category {GENERIC_CATEGORY!r} is not a navigation goal")
    return list(dict.fromkeys(names))


def _target(
    navgrid: NavGrid, reachable: np.ndarray, house: House, category: str,
    band: tuple[float, float], success_distance: float, view_points_per_goal: int,
    rng: np.random.Generator, visible: VisibilityCheck | None = None,
) -> _Target | None:
    objects = house.objects_of(category)
    cells = [
        goal_cells(navgrid, [o.box.footprint()], success_distance) & reachable for o in objects
    ]
    in_room = [c & room_cells(navgrid, house, o) for o, c in zip(objects, cells, strict=True)]
    if visible is not None:
        seen = [visible(navgrid, o, r if r.any() else c)
                for o, c, r in zip(objects, cells, in_room, strict=True)]
        objects, cells, in_room = (
            [x for x, keep in zip(items, seen, strict=True) if keep]
            for items in (objects, cells, in_room)
        )
    if not any(c.any() for c in in_room):
        return None
    success = np.logical_or.reduce(cells)
    field = goal_field(reachable, navgrid.spec, success)
    distance = field.distance
    starts = np.flatnonzero(roomy(reachable, navgrid.spec.resolution) & (distance >= band[0])
                            & (distance <= band[1]))
    if starts.size == 0:
        return None
    goals = [
        GoalInstance(
            object_id=int(o.instance_id),
            object_category=category,
            position=tuple(float(v) for v in o.box.center),
            view_points=_view_points(navgrid, r if r.any() else c, o, view_points_per_goal, rng),
            object_name=f"{category}_{o.instance_id}",
        )
        for o, c, r in zip(objects, cells, in_room, strict=True)
    ]
    return _Target(category, objects, goals, cells, starts, field,
                   np.argwhere(success))


def _view_points(
    navgrid: NavGrid, cells: np.ndarray, obj: HouseObject, count: int, rng: np.random.Generator
) -> tuple[ViewPoint, ...]:
    """A few of ``cells`` (reachable cells of the success region, in the object's room where
    there are any), facing the object."""
    flat = np.flatnonzero(cells)
    chosen = np.sort(rng.choice(flat, size=min(count, flat.size), replace=False))
    rows, cols = np.unravel_index(chosen, cells.shape)
    xs, ys = navgrid.spec.to_world(rows, cols)
    cx, cy = obj.box.center[0], obj.box.center[1]
    return tuple(
        ViewPoint(Pose(float(x), float(y), math.atan2(cy - y, cx - x)))
        for x, y in zip(xs, ys, strict=True)
    )


def _episode(
    episode_id: str, scene_id: str, navgrid: NavGrid, target: _Target, rng: np.random.Generator
) -> ObjectNavEpisode:
    cell = int(target.starts[int(rng.integers(target.starts.size))])
    row, col = np.unravel_index(cell, navgrid.spec.shape)
    x, y = (float(v) for v in navgrid.spec.to_world(row, col))
    source = np.unravel_index(int(target.field.nearest[row, col]), navgrid.spec.shape)
    closest = next(o for o, c in zip(target.objects, target.instance_cells, strict=True)
                   if c[source])
    euclidean = float(np.linalg.norm(np.subtract(closest.box.center, (x, y, 0.0))))
    resolution = navgrid.spec.resolution
    drive = taut_length(navgrid.free, target.field.path_from(row, col), resolution)
    straight = float(np.hypot(*(target.success_cells - (row, col)).T).min()) * resolution
    return ObjectNavEpisode(
        episode_id=episode_id,
        scene_id=scene_id,
        start_pose=Pose(x, y, float(rng.uniform(-math.pi, math.pi))),
        object_category=target.category,
        geodesic_distance=float(target.field.distance[row, col]),
        goals=list(target.goals),
        info={"euclidean_distance": euclidean, "closest_goal_object_id": int(closest.instance_id),
              "geodesic_to_euclid_ratio": drive / straight if straight > 0 else 1.0},
    )
