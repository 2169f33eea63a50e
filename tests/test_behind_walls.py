"""L* cut short behind a wall: two real episodes of the 4 m draws, in real ProcTHOR houses."""

from __future__ import annotations

import pytest

from effinav.episodes import GoalInstance, ObjectNavEpisode
from effinav.episodes.behind_walls import shortest_paths
from effinav.sim.navgrid import navigable_grid
from effinav.sim.procthor import load_procthor_house
from effinav.types import Pose
from tests.conftest import shared_path


def episode_in(houses, assets, index: int, start: Pose, category: str, goal_id: int):
    house = load_procthor_house(houses, index, assets)
    episode = ObjectNavEpisode("0", f"procthor/houses-train.jsonl.gz/{index}", start, category,
                               0.0, goals=[GoalInstance(goal_id, category, (0.0, 0.0, 0.0))])
    return house, navigable_grid(house), episode


@pytest.fixture(scope="module")
def procthor():
    return (shared_path("procthor", "houses-train.jsonl.gz"),
            shared_path("procthor", "asset-database.json"))


def test_a_toilet_beside_a_bedroom_wall_is_nearer_through_the_wall(procthor):
    """Episode 42 of the fourth 4 m draw: the maker measured L* 4.13 m, to bedroom cells
    within 1 m of the toilet through the bathroom wall; the way into the bathroom is 7.4 m."""
    house, navgrid, episode = episode_in(*procthor, 15, Pose(1.775, 1.625, 3.12), "toilet", 16)
    measured, in_room = shortest_paths(house, navgrid, episode)
    assert measured == pytest.approx(4.135, abs=0.01)  # what the episode file records
    assert in_room == pytest.approx(7.42, abs=0.05)


def test_a_toaster_in_open_reach_is_the_same_either_way(procthor):
    """Episode 54 of the fifth draw: the nearest success cell is in the toaster's own room."""
    house, navgrid, episode = episode_in(*procthor, 19, Pose(9.525, 10.325, 1.24), "toaster", 54)
    measured, in_room = shortest_paths(house, navgrid, episode)
    assert measured == pytest.approx(6.81, abs=0.01) and in_room == measured


def test_an_episode_whose_goal_is_not_in_the_house_is_named(procthor):
    house, navgrid, episode = episode_in(*procthor, 19, Pose(9.525, 10.325, 1.24), "toaster", 999)
    with pytest.raises(ValueError, match="has no toaster instance the episode lists"):
        shortest_paths(house, navgrid, episode)
