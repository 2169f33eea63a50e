"""The oracle: an offline STAND-IN for the VLM, answering from simulator ground truth.

It lets the whole EffiNav decision loop (ask, summarise, parse, retry, check, fall back) run
where no model is available: in tests, CI and quick simulator runs. It answers the same
prompts a real VLM gets, in the same free-text style, but its judgement comes from
ground truth plus the common-sense priors of :mod:`effinav.sim.categories`, not from the
pixels it is sent. It never reads where the goal is: only what is visible in the image
(the semantic labels and the depth), the rooms a region leads into, and the agent's own map.
Its numbers say how well the decision loop works with a sensible decision maker, never how
well a VLM would do.

The side channel
    ``ask(images, prompt)`` carries only pixels and text, so before every question with
    images the agent hands the oracle an :class:`OracleContext` through ``observe``; real
    backends have no ``observe`` and the agent guards the call. ``offered`` says which
    regions the image shows as 1..K, in that order (after pruning or a rejection the agent
    renumbers), and ``checking`` which region the check image paints::

        context = OracleContext(goal, observation, regions, projected, map=layers)
        if hasattr(vlm, "observe"):
            vlm.observe(dataclasses.replace(context, offered=remaining))
        ego = ask_choice(vlm, [draw_numbered(rgb, shown)], goal, len(remaining))
        chosen = remaining[ego.parsed - 1]
        if hasattr(vlm, "observe"):
            vlm.observe(dataclasses.replace(context, offered=remaining, checking=chosen))
        check = ask_yes_no(vlm, [check_image], goal)

    The text-only summary questions need no context: the oracle recognises its own previous
    answer quoted in the summary prompt and replies with the bare number or yes / no.

How it decides
    *Ego select* scores each offered region: the goal visible in or just around it (decisive),
    the prior P(goal | room type) of the room it leads into (ground truth from ``room_lookup``
    when the simulator gives one, else guessed from the objects visible around it), objects
    that usually stand near the goal, and how much new space it opens onto: the share of its
    projection outside explored space, times the share of its pixels that show open space
    rather than a wall the robot's map already holds (the far wall of the next room, seen
    through a doorway, does not close the way while that room is still unexplored). Under
    odometry drift that wall is looked up on ``true_map``, where the pixels really are.
    The room and object hints count less for a region leading into the room the robot
    stands in (it has just looked around there; another room of the same type, the bedroom
    next door, counts in full). Several images (a look-around) are one
    question: ``more_views`` carries their regions. The best score wins, ties going to the
    larger region. *Global check* says yes unless the painted region opens onto little new
    space: it lies mostly inside explored space, or it is mostly a wall (and the goal is not
    visible there).
    With ``error_rate`` p, each image question is answered wrongly with probability p: another
    region picked at random, or the verdict flipped; each question's draw is keyed on the seed,
    its number and where it is asked, so runs repeat and episodes err independently.
"""

from __future__ import annotations

import dataclasses
import math
import re
import zlib
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import cv2
import numpy as np

from effinav.grid import GridSpec
from effinav.mapping.projection import observation_camera_to_world, pixel_points_world
from effinav.perception.candidates import CandidateRegions, depth_at, explored_depth
from effinav.sim.categories import (
    CATEGORIES,
    GENERIC_CATEGORY,
    canonical_category,
    co_occurring,
    likely_rooms,
    room_type,
)
from effinav.sim.house import House
from effinav.trace import MapLayers
from effinav.types import Observation
from effinav.vlm.base import VLM, VLMError

GOAL_WEIGHT = 10.0
"""Score of a region with the goal itself in view: outweighs every hint together."""
ROOM_WEIGHT = 4.0
"""Times P(goal | room type the region leads into)."""
COMPANION_WEIGHT = 1.5
"""Per visible object that usually stands near the goal (at most MAX_COMPANIONS count)."""
MAX_COMPANIONS = 2
NOVELTY_WEIGHT = 2.0
"""Times the region's new space (:attr:`_Evidence.new_space`)."""
REVISIT_DEPTH_M = 0.5
"""A projected point deeper than this inside the explored area is a revisit."""
MIN_PIXEL_FRACTION = 0.0005
"""Fewest pixels of a category (as a share of the image) for it to count as visible."""
RING_FRACTION = 0.04
"""Pixels "around" a region: within this share of the image width of it."""
OUTSIDE_PENALTY = 8.0
"""Subtracted for a region that looks outside through a window: a VLM sees sky and garden,
not a way on. Only known with ``room_lookup`` (ground truth)."""
OUTSIDE_SHARE = 0.3
"""A region with fewer than this share of its projected points inside a room is outside."""
SAME_ROOM_DISCOUNT = 0.3
"""Factor on the hints (room prior, companions) of a region that leads back into the room the
robot stands in: it has looked around this room without seeing the goal, so a VLM would look
elsewhere first. Only known with ``room_lookup``, which tells rooms apart."""
ROOM_SAMPLES = 32
"""Projected points per region sent to ``room_lookup``."""
LIKELY_PRIOR = 0.5
"""A room type with at least this P(goal | room) is worth saying so in the answer."""
NEW_SHARE = 0.5
"""A region with at least this much new space leads to unexplored space."""
OPEN_SAMPLES = 2000
"""Pixels per region looked at for :func:`_open_share`."""
NEAR_M = 1.0
"""How far around a region's points :func:`_unexplored_near` looks, metres (in x and in y)."""
NEAR_GRID = 5
"""Offsets per axis in that square: 5 x 5 floor samples around each point."""
NEAR_POINTS = 8
"""Region points :func:`_unexplored_near` looks around (a sample, evenly spaced)."""

_CHECK_PROMPT = re.compile(r"yes or no|top-down|colou?red area", re.IGNORECASE)
_DETECT_PROMPT = re.compile(r"bbox", re.IGNORECASE)


@dataclass(frozen=True)
class RoomAt:
    """A room of the house as ground truth names it: its type, and which room of the house it
    is (a house has several bedrooms; the robot looking around one has not seen the next)."""

    room_type: str
    room_id: int


RoomLookup = Callable[[float, float], RoomAt | None]
"""Ground truth: the room at a world (x, y), None outside every room."""


def house_room_lookup(house: House) -> RoomLookup:
    """The ground-truth :data:`RoomLookup` of a built-in simulator house."""
    from effinav.envs.sim_env import room_at

    def lookup(x: float, y: float) -> RoomAt | None:
        room = room_at(house, x, y)
        return None if room is None else RoomAt(room.room_type, room.room_id)

    return lookup


@dataclass
class OracleContext:
    """What the oracle may know about the next question with images (see the module)."""

    goal: str
    """The goal category the agent is looking for (any alias of effinav.sim.categories)."""
    observation: Observation
    """The current frame; its ``semantic`` ground truth must be set (simulators only)."""
    regions: CandidateRegions
    """The candidate regions of ``observation``, with their own numbers (ids)."""
    projected: dict[int, np.ndarray]
    """Region id -> N x 2 world (x, y) points of its projection (``project_regions``)."""
    map: MapLayers | None = None
    """The agent's map now; without it no region counts as explored."""
    offered: list[int] | None = None
    """The region ids the ego image numbers 1..K, in that order; None: all, as numbered."""
    checking: int | None = None
    """For the global check: the id of the region painted in the check image."""
    room_lookup: RoomLookup | None = None
    """Ground truth: the room at a world (x, y), None outside every room. Only a simulator
    knows it (for SimEnv: the type and id of ``room_at(env.house, x, y)``); without it the
    room type a region leads into is guessed from the objects around it. Map points are
    asked at their true places (``map_frame_lookup``): the odometry may drift."""
    more_views: list[tuple[Observation, CandidateRegions]] = field(default_factory=list)
    """Further views the same question shows (a look-around: left, behind, right), each
    with its regions; region ids are unique across all views (``projected`` holds them all)."""
    true_map: MapLayers | None = None
    """Ground truth: the same frames mapped at their true poses (``TrueFrameMap``), None while
    the odometry is exact. Only what the pixels show is judged on it (whether a region ends
    on a wall already seen); what the check image shows stays ``map``."""

    @property
    def views(self) -> list[tuple[Observation, CandidateRegions]]:
        return [(self.observation, self.regions), *self.more_views]

    @property
    def all_ids(self) -> list[int]:
        return [i for _, regions in self.views for i in regions.ids]

    @property
    def options(self) -> list[int]:
        """The region ids shown as 1..K."""
        return self.all_ids if self.offered is None else list(self.offered)

    def view_of(self, region: int) -> tuple[Observation, CandidateRegions]:
        """The view that holds region ``region``."""
        for observation, regions in self.views:
            if region in regions.ids:
                return observation, regions
        raise VLMError(f"the oracle stand-in was asked about region {region}, which no view "
                       f"of the context holds (ids {self.all_ids})")


@dataclass
class _Evidence:
    """What the oracle found out about one region."""

    region: int
    area: int
    goal_visible: bool
    companions: list[str]
    room: str | None
    """The room type the region leads into."""
    prior: float
    novelty: float
    """Share of its projection not deep inside explored space."""
    open_share: float = 1.0
    """Share of its pixels that show open space (see :func:`_open_share`); for a region
    leading into another room, at least the share of that room around it still unexplored
    (see :func:`_unexplored_near`)."""
    outside: bool = False
    """The region shows the outside of the house (through a window): no way on."""
    same_room: bool = False
    """The region leads back into the room the robot stands in."""

    @property
    def new_space(self) -> float:
        """How much unexplored space the region opens onto, 0..1: open and not yet seen."""
        return self.novelty * self.open_share

    @property
    def score(self) -> float:
        hints = (ROOM_WEIGHT * self.prior
                 + COMPANION_WEIGHT * min(len(self.companions), MAX_COMPANIONS))
        if self.same_room:
            hints *= SAME_ROOM_DISCOUNT
        return (GOAL_WEIGHT * self.goal_visible + hints + NOVELTY_WEIGHT * self.new_space
                - OUTSIDE_PENALTY * self.outside)


class OracleVLM(VLM):
    """A stand-in VLM that answers ego-select, global-check and summary questions from
    ground truth (see the module docstring). ``error_rate`` in [0, 1] makes it err."""

    name = "oracle"
    is_stand_in = True
    """Its answers come from simulator ground truth, not from a model."""

    def __init__(self, error_rate: float = 0.0, seed: int = 0,
                 room_lookup: RoomLookup | None = None) -> None:
        super().__init__(timeout_s=None, max_retries=0)
        self.room_lookup = room_lookup
        """Ground-truth room at (x, y) from the simulator, used when a context gives none
        (the app sets it from the house; the agent never sees the house)."""
        if not 0.0 <= error_rate <= 1.0:
            raise ValueError(f"oracle error_rate must be in [0, 1], got {error_rate}")
        self.error_rate = error_rate
        self.seed = seed
        self._questions = 0
        """Questions with images asked so far (part of each question's random key)."""
        self._context: OracleContext | None = None
        self._last: tuple[str, str] | None = None
        """(free-text answer, its bare summary) of the last question with images."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}(stand-in, error_rate={self.error_rate}, seed={self.seed})"

    def observe(self, context: OracleContext) -> None:
        """Set what the next question with images is about (replaces the previous context)."""
        self._context = context

    def answered_elsewhere(self, images: list[np.ndarray], prompt: str) -> None:
        """Count a replayed question with images as asked: each question's errors are keyed on
        its number, so after a hand-over the stand-in errs where the recorded run did."""
        if images and not _DETECT_PROMPT.search(prompt):
            self._questions += 1

    def _answer(self, images: list[np.ndarray], prompt: str) -> str:
        if not images:
            return self._summarise(prompt)
        if _DETECT_PROMPT.search(prompt):
            raise VLMError("the oracle stand-in does not answer detection questions; use the "
                           "ground-truth detector in the simulator")
        context = self._require_context()
        rng = self._question_rng(context)
        erred = self.error_rate > 0 and rng.random() < self.error_rate
        if _CHECK_PROMPT.search(prompt):
            text, summary = self._check(context, erred)
        else:
            text, summary = self._select(context, erred, rng)
        self._last = (text, summary)
        return text

    def _question_rng(self, context: OracleContext) -> np.random.Generator:
        """The randomness of one question, keyed on ``seed``, the question's number and the
        goal and pose it is asked at. One stream per oracle would err at the same question
        numbers in every episode (each evaluated episode builds its own oracle), so errors
        would be the same across episodes, not independent; keyed on the situation they are
        independent, and an episode still errs the same way in ``effinav run`` and ``eval``."""
        self._questions += 1
        pose = context.observation.pose
        key = (f"{self.seed}:{self._questions}:{context.goal}:"
               f"{pose.x:.3f}:{pose.y:.3f}:{pose.yaw:.3f}")
        return np.random.default_rng(zlib.crc32(key.encode()))

    # -- questions ------------------------------------------------------------------------
    def _select(self, context: OracleContext, erred: bool,
                rng: np.random.Generator) -> tuple[str, str]:
        """Module a: the best-scoring region, or a random other one when erring. Answers
        name the number the image shows, not the region id."""
        options = context.options
        if not options:
            raise VLMError("the oracle stand-in was asked to choose an area, but the context "
                           "offers none")
        facts = _map_facts(context)
        evidence = [self._evidence(context, region, facts) for region in options]
        best = max(evidence, key=lambda e: (e.score, e.area))
        others = [e for e in evidence if e is not best]
        if erred and others:
            best = others[int(rng.integers(len(others)))]
        number = options.index(best.region) + 1
        return _select_text(best, number, _display(context.goal)), str(number)

    def _check(self, context: OracleContext, erred: bool) -> tuple[str, str]:
        """Module b: yes unless the painted region mostly revisits explored space."""
        region = context.checking
        if region is None or region not in context.all_ids:
            raise VLMError(
                "the oracle stand-in was asked the global check, but OracleContext.checking "
                f"is {region!r}; set it to the id of the region painted green (one of "
                f"{context.all_ids})"
            )
        evidence = self._evidence(context, region, _map_facts(context))
        good = (evidence.goal_visible or evidence.new_space >= NEW_SHARE) and not evidence.outside
        if erred:
            good = not good
        return _check_text(evidence, good, _display(context.goal)), "yes" if good else "no"

    def _summarise(self, prompt: str) -> str:
        """A text-only question: the summary of the oracle's own last answer."""
        if self._last is None or self._last[0] not in prompt:
            raise VLMError("the oracle stand-in only summarises its own last answer, which this "
                           "text-only prompt does not quote")
        return self._last[1]

    def _require_context(self) -> OracleContext:
        context = self._context
        if context is None:
            raise VLMError("the oracle stand-in needs observe(OracleContext(...)) before each "
                           "question with images; it cannot judge from pixels")
        for observation, regions in context.views:
            semantic = observation.semantic
            if semantic is None:
                raise VLMError("the oracle stand-in needs the simulator's semantic ground "
                               "truth; this observation has none (use a real VLM on real data)")
            if semantic.shape != regions.labels.shape:
                raise VLMError(f"the candidate labels {regions.labels.shape} do not match "
                               f"the semantic image {semantic.shape}")
        return context

    # -- evidence -------------------------------------------------------------------------
    def _evidence(self, context: OracleContext, region: int,
                  facts: _MapFacts | None) -> _Evidence:
        goal = canonical_category(context.goal)
        observation, regions = context.view_of(region)
        visible = _visible_categories(observation.semantic, _around(regions, region))
        companions = [c for c in co_occurring(goal) if c in visible]
        points = np.asarray(context.projected.get(region, ()), dtype=np.float64).reshape(-1, 2)
        world_lookup = context.room_lookup or self.room_lookup
        lookup = map_frame_lookup(world_lookup, observation) if world_lookup else None
        rooms = _rooms_under(points, lookup) if lookup else []
        leads_into = _room_of(rooms)
        outside = lookup is not None and _inside_share(rooms) < OUTSIDE_SHARE
        now = context.observation
        here = world_lookup(*(now.true_pose or now.pose).xy) if world_lookup else None
        same_room = leads_into is not None and leads_into == here
        if leads_into is not None:
            room = room_type(leads_into.room_type)
        else:
            room = _room_from_objects(visible)
        prior = dict(likely_rooms(goal)).get(room, 0.0) if room else 0.0
        inside = regions.labels == region
        open_share = _pixels_open_share(observation, inside, context, facts)
        next_door = leads_into is not None and here is not None and leads_into != here
        if next_door and open_share < 1.0:  # at 1.0 there is nothing to add: skip the lookups
            open_share = max(open_share,
                             _unexplored_near(points, leads_into, lookup, context.map))
        return _Evidence(region, int(np.count_nonzero(inside)), goal in visible, companions,
                         room, prior, _novelty(points, context.map, facts), open_share,
                         outside, same_room)


def _around(regions: CandidateRegions, region: int) -> tuple[tuple[slice, slice], np.ndarray]:
    """The pixels in and around a region: a window of the image and a bool mask in it (the
    region grown by RING_FRACTION of the image width; a square grows fast and is no worse)."""
    height, width = regions.labels.shape
    radius = max(1, round(RING_FRACTION * width))
    x0, y0, x1, y1 = next(c.box for c in regions.regions if c.id == region)
    window = (slice(max(y0 - radius, 0), min(y1 + radius, height)),
              slice(max(x0 - radius, 0), min(x1 + radius, width)))
    mask = (regions.labels[window] == region).astype(np.uint8)
    kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (2 * radius + 1, 2 * radius + 1))
    return window, cv2.dilate(mask, kernel).astype(bool)


def _visible_categories(semantic: np.ndarray, where) -> set[str]:
    """Categories with enough pixels in ``where`` (a window and a mask in it, see
    :func:`_around`) of the semantic image (-1 for none)."""
    window, mask = where
    labels = semantic[window][mask]
    counts = np.bincount(labels + 1, minlength=len(CATEGORIES) + 1)[1:]
    least = max(1, round(MIN_PIXEL_FRACTION * semantic.size))
    return {CATEGORIES[i] for i in np.flatnonzero(counts >= least)}


def map_frame_lookup(lookup: RoomLookup, observation: Observation) -> RoomLookup:
    """``lookup`` for points of the agent's map placed from ``observation``.

    The map, and every region projected onto it, is built at the odometry pose; rooms are
    ground truth in the world. Under drift a region's projection lies beside where its pixels
    really are, while a VLM looking at the pixels sees the room they really show: asking the
    house at the projection would make the stand-in err where no VLM would (a doorway's room
    taken for the one beside it). The rigid motion from the frame's odometry pose to its true
    pose takes the points back where they are; exact odometry leaves the lookup as it is."""
    true, pose = observation.true_pose, observation.pose
    if true is None or true == pose:
        return lookup
    turn = true.yaw - pose.yaw
    cos, sin = math.cos(turn), math.sin(turn)

    def in_world(x: float, y: float) -> RoomAt | None:
        dx, dy = x - pose.x, y - pose.y
        return lookup(true.x + cos * dx - sin * dy, true.y + sin * dx + cos * dy)

    return in_world


def _rooms_under(points: np.ndarray, lookup: RoomLookup) -> list[RoomAt | None]:
    """The room under each of (a sample of ROOM_SAMPLES of) the points, None outside."""
    if len(points) == 0:
        return []
    return [lookup(float(x), float(y)) for x, y in points[_spread(len(points), ROOM_SAMPLES)]]


def _room_of(rooms: list[RoomAt | None]) -> RoomAt | None:
    """The room most of the sampled points lie in, None if none is in a room."""
    counts = Counter(r for r in rooms if r is not None)
    return counts.most_common(1)[0][0] if counts else None


def _inside_share(rooms: list[RoomAt | None]) -> float:
    """Share of the sampled points that lie in some room (0 without points)."""
    return float(np.mean([r is not None for r in rooms])) if rooms else 0.0


def _room_from_objects(visible: set[str]) -> str | None:
    """The room type the visible objects suggest most (sum of P(object | room)), if any."""
    scores: Counter[str] = Counter()
    for category in visible - {GENERIC_CATEGORY}:
        for room, p in likely_rooms(category):
            scores[room] += p
    return scores.most_common(1)[0][0] if scores else None


class _MapFacts(NamedTuple):
    """What every region of one question reads off the agent's map, computed once."""

    depth: np.ndarray
    """:func:`explored_depth` of the explored layer."""
    walls: np.ndarray
    """bool, the obstacle cells grown by one cell (8-neighbourhood)."""
    true_walls: np.ndarray | None
    """The same of ``OracleContext.true_map`` (None without one)."""


def _map_facts(context: OracleContext) -> _MapFacts | None:
    """The :class:`_MapFacts` of the context's maps (once per question), None without a map."""
    map_layers = context.map
    if map_layers is None:
        return None
    true_map = context.true_map
    return _MapFacts(explored_depth(map_layers.explored, map_layers.spec.resolution),
                     _grown(map_layers.obstacle),
                     None if true_map is None else _grown(true_map.obstacle))


def _grown(obstacle: np.ndarray) -> np.ndarray:
    return cv2.dilate(obstacle.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0


def _novelty(points: np.ndarray, map_layers: MapLayers | None,
             facts: _MapFacts | None) -> float:
    """Share of the points not deeper than REVISIT_DEPTH_M inside the explored area, given
    the map and its :func:`_map_facts` (all of them without a map; none without points)."""
    if map_layers is None or facts is None:
        return 1.0
    if len(points) == 0:
        return 0.0
    return float(np.mean(depth_at(facts.depth, map_layers.spec, points) <= REVISIT_DEPTH_M))


def _open_share(observation: Observation, inside: np.ndarray, spec: GridSpec | None,
                walls: np.ndarray | None) -> float:
    """Share of a region's pixels (``inside``, a sample of them) that show open space: no
    depth return, or a surface the map (``spec``) does not yet hold as an obstacle (within
    one cell: ``walls``, see :class:`_MapFacts`).

    In a small room the regions lie beyond 3.5 or 2.5 m and are often the room's own far
    wall, which the map already holds; a VLM sees a bare wall, no way on, while the region's
    projection, at the threshold along the ray, sits at the edge of explored space and would
    count as new. A wall beyond the map's range (seen through a doorway 5 m away) is not
    mapped yet, and counts as open. All pixels count as open without a map."""
    rows, cols = np.nonzero(inside)
    if rows.size == 0:
        return 0.0
    if spec is None or walls is None:
        return 1.0
    picks = _spread(rows.size, OPEN_SAMPLES)
    rows, cols = rows[picks], cols[picks]
    depth = observation.depth[rows, cols].astype(np.float64)
    valid = np.isfinite(depth) & (depth > 0)
    points = pixel_points_world(depth[valid], rows[valid], cols[valid],
                                observation.intrinsics, observation_camera_to_world(observation))
    closed = np.count_nonzero(spec.values_at(walls, points[:, :2]))
    return 1.0 - closed / rows.size


def _pixels_open_share(observation: Observation, inside: np.ndarray, context: OracleContext,
                       facts: _MapFacts | None) -> float:
    """:func:`_open_share` where the pixels really are: on ``context.true_map`` at the view's
    true pose when its odometry has drifted (a wall seen again from a drifted pose lands off
    the cells that hold it, and would look open), else on the agent's map with ``facts``."""
    if facts is None:
        return _open_share(observation, inside, None, None)
    true_pose = observation.true_pose
    if facts.true_walls is None or true_pose is None or true_pose == observation.pose:
        return _open_share(observation, inside, context.map.spec, facts.walls)
    return _open_share(dataclasses.replace(observation, pose=true_pose), inside,
                       context.true_map.spec, facts.true_walls)


def _unexplored_near(points: np.ndarray, room: RoomAt, lookup: RoomLookup,
                     map_layers: MapLayers | None) -> float:
    """Share of the floor of ``room`` within NEAR_M of the region's points (a sample of
    them) that the map has not explored yet; 1 without a map, 0 when none of it is in
    ``room``.

    A region seen through a doorway often ends on the far wall of the next room, which the
    map already holds when it is within range: its pixels are a mapped wall, yet the room
    around that wall, beside the narrow cone seen through the doorway, is unexplored, and on
    the top-down image a VLM sees the green area reach into white space. Once that room is
    explored the same wall is no way on again."""
    if map_layers is None:
        return 1.0
    if len(points) == 0:
        return 0.0
    offsets = np.linspace(-NEAR_M, NEAR_M, NEAR_GRID)
    grid = np.stack(np.meshgrid(offsets, offsets), axis=-1).reshape(-1, 2)
    near = (points[_spread(len(points), NEAR_POINTS)][:, None, :] + grid[None]).reshape(-1, 2)
    near = near[[lookup(float(x), float(y)) == room for x, y in near]]
    if len(near) == 0:
        return 0.0
    seen = map_layers.spec.values_at(np.asarray(map_layers.explored, dtype=bool), near,
                                     outside=False)
    return float(np.mean(~seen))


def _spread(count: int, most: int) -> np.ndarray:
    """Indices of at most ``most`` of ``count`` items, evenly spaced from first to last: a
    sample that still covers a whole region."""
    return np.linspace(0, count - 1, min(count, most)).astype(int)


def _display(category: str) -> str:
    return canonical_category(category).replace("_", " ")


def _select_text(e: _Evidence, k: int, goal: str) -> str:
    """A VLM-like reason for choosing region ``e``, shown as number ``k``; it mentions no
    other number, so the summary has one answer to find."""
    if e.goal_visible:
        return f"I can see a {goal} in area {k}, so I would choose {k}."
    clauses = []
    if e.room:
        likely = f", where a {goal} is often found," if e.prior >= LIKELY_PRIOR else ""
        clauses.append(f"leads into what looks like a {e.room}{likely}")
    if e.new_space >= NEW_SHARE:
        clauses.append("opens onto space the robot has not explored yet")
    companion = f"a {e.companions[0]}, which is usually near a {goal}" if e.companions else ""
    if clauses:
        text = f"Area {k} " + " and ".join(clauses).rstrip(",")
        if companion:
            text += f"; I can also see {companion}"
    elif companion:
        text = f"Area {k} shows {companion}"
    else:
        text = f"I see no clear sign of a {goal}, but area {k} looks the most open"
    return f"{text}, so I would choose {k}."


def _check_text(e: _Evidence, good: bool, goal: str) -> str:
    if not good and e.outside:
        return ("No. The green area lies outside the walls of the house, beyond a window; "
                f"the {goal} cannot be reached that way.")
    if not good and e.open_share < NEW_SHARE:
        return ("No. The green area ends at a wall the robot has already seen; it does not "
                f"lead on to new space where the {goal} could be.")
    if not good:
        return ("No. The green area lies mostly inside space the robot has already explored, "
                f"so going there would only revisit it instead of finding the {goal}.")
    if e.goal_visible:
        return f"Yes. The green area leads to where the {goal} is, so it is a good option."
    towards = ""
    if e.room and e.prior >= LIKELY_PRIOR:
        towards = f", towards what looks like a {e.room}, where a {goal} is often found"
    return (f"Yes. The green area reaches past the explored floor into unexplored "
            f"space{towards}, so it is a good option to find the {goal}.")
