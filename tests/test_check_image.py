"""The global-check image: the colours the prompt promises, north up, cropped and scaled."""

from __future__ import annotations

import math

import numpy as np

from effinav.grid import GridSpec
from effinav.perception.check_image import (
    AGENT_COLOR,
    CANDIDATE_COLOR,
    EXPLORED_COLOR,
    FRONTIER_COLOR,
    OBSTACLE_COLOR,
    UNKNOWN_COLOR,
    render_check_image,
)
from effinav.trace import MapLayers
from effinav.types import Pose
from effinav.vlm.prompts import load_prompt, template_fields

RES = 0.05
SIZE = 500
PX_PER_M = SIZE / 5.0
"""The explored block plus the 1 m margin is exactly the 5 m grid, so 100 px per metre."""


def layers() -> MapLayers:
    spec = GridSpec(0.0, 0.0, RES, 100, 100)
    explored = np.zeros(spec.shape, dtype=bool)
    explored[20:80, 20:80] = True  # x and y from 1 m to 4 m
    obstacle = np.zeros(spec.shape, dtype=bool)
    obstacle[30:50, 70] = True  # a wall at x = 3.5 m, y 1.5 .. 2.5 m
    return MapLayers(spec, obstacle, explored.copy(), explored)


def pixel(image: np.ndarray, x: float, y: float) -> tuple[int, ...]:
    """The colour at world (x, y) for this test's window (the whole grid, north up)."""
    return tuple(int(c) for c in image[int((5.0 - y) * PX_PER_M), int(x * PX_PER_M)])


NORTH = Pose(2.0, 2.0, math.pi / 2)


def render(pose=NORTH, candidate=((3.0, 3.8), (3.2, 3.8)), size=SIZE):
    return render_check_image(layers(), pose, np.array(candidate), np.array([[1.5, 3.5]]),
                              size=size)


def test_colours_at_the_candidate_agent_explored_obstacle_and_unknown():
    image = render()
    assert image.shape == (SIZE, SIZE, 3) and image.dtype == np.uint8
    assert pixel(image, 2.0, 2.0) == AGENT_COLOR
    assert pixel(image, 3.1, 3.8) == CANDIDATE_COLOR
    assert pixel(image, 3.1, 3.95) == CANDIDATE_COLOR  # widened beyond the bare points
    assert pixel(image, 1.5, 1.5) == EXPLORED_COLOR
    assert pixel(image, 3.52, 2.0) == OBSTACLE_COLOR
    assert pixel(image, 0.3, 0.3) == UNKNOWN_COLOR
    assert pixel(image, 1.5, 3.5) == FRONTIER_COLOR


def test_map_is_north_up_and_the_arrow_points_along_the_heading():
    north = render(NORTH)
    assert pixel(north, 2.0, 2.1) == AGENT_COLOR  # the tip, ahead (north = up)
    assert pixel(north, 2.0, 1.92) != AGENT_COLOR  # the notch behind
    east = render(Pose(2.0, 2.0, 0.0))
    assert pixel(east, 2.1, 2.0) == AGENT_COLOR
    assert pixel(east, 1.92, 2.0) != AGENT_COLOR


def test_obstacles_stay_black_over_the_candidate():
    image = render(candidate=((3.5, 2.0),))
    assert pixel(image, 3.52, 2.0) == OBSTACLE_COLOR
    assert pixel(image, 3.4, 2.0) == CANDIDATE_COLOR


def test_the_window_grows_to_show_a_candidate_beyond_the_map():
    image = render(candidate=((8.0, 2.0),), size=256)
    assert image.shape == (256, 256, 3)
    assert (image == CANDIDATE_COLOR).all(axis=2).any()
    assert (image == EXPLORED_COLOR).all(axis=2).any()


def test_the_prompt_describes_these_colours():
    prompt = load_prompt("global_check").lower()
    assert template_fields(load_prompt("global_check")) == ["goal"]
    for words in ("light grey", "black", "white", "purple", "red arrow", "green"):
        assert words in prompt
