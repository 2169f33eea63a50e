"""L* cut short behind a wall: two real episodes of the 4 m draws, in real ProcTHOR houses."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import pytest

from effinav.episodes import GoalInstance, ObjectNavEpisode, write_episodes
from effinav.episodes.behind_walls import shortest_paths
from effinav.sim.navgrid import navigable_grid
from effinav.sim.procthor import load_procthor_house
from effinav.types import Pose
from tests.conftest import PROJECT_ROOT

TOILET = (15, Pose(1.775, 1.625, 3.12), "toilet", 16)
"""Episode 42 of the fourth 4 m draw: house, start, goal category, goal instance."""
TOASTER = (19, Pose(9.525, 10.325, 1.24), "toaster", 54)
"""Episode 54 of the fifth 4 m draw."""


def episode_in(houses, assets, index: int, start: Pose, category: str, goal_id: int):
    house = load_procthor_house(houses, index, assets)
    episode = ObjectNavEpisode("0", f"procthor/houses-train.jsonl.gz/{index}", start, category,
                               0.0, goals=[GoalInstance(goal_id, category, (0.0, 0.0, 0.0))])
    return house, navigable_grid(house), episode


def test_a_toilet_beside_a_bedroom_wall_is_nearer_through_the_wall(procthor_train):
    """Episode 42 of the fourth 4 m draw: the maker measured L* 4.13 m, to bedroom cells
    within 1 m of the toilet through the bathroom wall; the way into the bathroom is 7.4 m."""
    house, navgrid, episode = episode_in(*procthor_train, *TOILET)
    measured, in_room = shortest_paths(house, navgrid, episode)
    assert measured == pytest.approx(4.135, abs=0.01)  # what the episode file records
    assert in_room == pytest.approx(7.42, abs=0.05)


def test_a_toaster_in_open_reach_is_the_same_either_way(procthor_train):
    """Episode 54 of the fifth draw: the nearest success cell is in the toaster's own room."""
    house, navgrid, episode = episode_in(*procthor_train, *TOASTER)
    measured, in_room = shortest_paths(house, navgrid, episode)
    assert measured == pytest.approx(6.81, abs=0.01) and in_room == measured


def test_an_episode_whose_goal_is_not_in_the_house_is_named(procthor_train):
    house, navgrid, episode = episode_in(*procthor_train, *TOASTER[:3], 999)
    with pytest.raises(ValueError, match="has no toaster instance the episode lists"):
        shortest_paths(house, navgrid, episode)


def test_the_script_rescores_a_results_folder(procthor_train, tmp_path):
    """Two episodes, one cut short behind a wall; a made-up run that drove 8 m in each."""
    houses, assets = procthor_train
    toilet = episode_in(houses, assets, *TOILET)[2]
    toaster = episode_in(houses, assets, *TOASTER)[2]
    toaster.episode_id = "1"
    write_episodes(tmp_path / "two.json.gz", [toilet, toaster])
    run = tmp_path / "run"
    run.mkdir()
    (run / "results.jsonl").write_text("".join(
        json.dumps({"episode_id": e, "success": True, "spl": spl, "path_length": 8.0}) + "\n"
        for e, spl in (("0", 4.135 / 8), ("1", 6.81 / 8))))
    result = subprocess.run(
        [sys.executable, "scripts/behind-walls.py", str(tmp_path / "two.json.gz"),
         "--houses", str(houses), "--assets", str(assets), "--results", str(run)],
        cwd=PROJECT_ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0].startswith("2 episodes; L* ends behind a wall in 1 (in-room L* longer by")
    expected = (7.42 + 6.81) / 16  # the in-room L* over the 8 m driven
    assert lines[1].startswith(f"{run}: 2 episodes, SPL {(4.135 + 6.81) / 16:.3f} as run, ")
    assert abs(float(lines[1].split(", ")[-1].split()[0]) - expected) < 0.005


@pytest.fixture(scope="module")
def toilet_house(procthor_train):
    return episode_in(*procthor_train, *TOILET)


@pytest.mark.parametrize("in_room", [False, True])
def test_the_simulator_can_keep_success_in_the_goals_room(toilet_house, in_room):
    """``episode.success_in_room``: L* is the in-room one, and the bedroom spot 0.44 m from
    the toilet through the wall (where episode 42's robot stood at step 62) is no success."""
    from effinav.envs.sim_env import SimEnv

    house, navgrid, episode = toilet_house
    env = SimEnv(house, navgrid=navgrid, success_in_room=in_room)
    env.reset(episode)
    assert env.geodesic_distance() == pytest.approx(
        shortest_paths(house, navgrid, episode)[int(in_room)])
    behind = dataclasses.replace(episode, start_pose=Pose(3.56, 5.27, 1.57))
    env.reset(behind)
    assert env.is_success() is (not in_room)
    if in_room:  # the way round through the bathroom door, not the straight way in
        assert env.distance_to_goal() > 3.0
    else:
        assert env.distance_to_goal() == 0.0
    env.close()
