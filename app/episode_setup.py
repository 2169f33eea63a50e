"""From command-line arguments to (env, episode): the part every running command shares.

``--env sim`` generates a house for ``--seed`` that is guaranteed to hold the goal category;
``--env procthor`` loads house ``--house-index`` of a ProcTHOR file; ``--episodes FILE
--episode-id ID`` replays a stored episode in whichever house its scene id names; ``--env
habitat --episodes FILE --scenes-dir DIR`` runs a stored Habitat episode (HM3D ObjectNav, OVON,
GOAT-Bench) in habitat-sim, with DIR the scene dataset root; ``--env kinect-playback
--recording FILE.mkv`` plays real Azure Kinect frames (app.real_setup).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

from app.commands.common import (
    DEFAULT_CAMERA_HEIGHT,
    comma_names,
    given_goal,
    given_seed,
    int_at_least,
    int_from_to,
    positive_float,
)
from effinav.envs.base import Env
from effinav.envs.sim_env import SimEnv
from effinav.episodes.maker import make_episodes
from effinav.episodes.model import ObjectNavEpisode
from effinav.episodes.scenes import generated_scene_id, procthor_scene_id, resolve_scene
from effinav.settings import RunConfig, require_matching_body
from effinav.sim.categories import canonical_category
from effinav.sim.house import House
from effinav.vlm.oracle import RoomLookup, house_room_lookup

SIM_ENVS = ("sim", "procthor")
ENVS = (*SIM_ENVS, "habitat", "kinect-playback")


def add_episode_args(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("episode")
    group.add_argument("--env", default=None, choices=ENVS,
                       help="sim: a generated house; procthor: a ProcTHOR house; habitat: a "
                            "stored episode in habitat-sim (needs --episodes and --scenes-dir); "
                            "kinect-playback: a recorded Azure Kinect clip (needs --recording; "
                            "default: kinect-playback with --recording, procthor with --houses "
                            "and no --episodes, else sim)")
    group.add_argument("--goal", default=None,
                       help="goal category, e.g. bed, toilet, 'table lamp' (default bed)")
    group.add_argument("--goals", default=None,
                       help="multi-goal episode: comma-separated categories found in order, "
                            "e.g. bed,toilet,bed (the generated house holds every one)")
    group.add_argument("--seed", type=int_at_least(0), default=None,
                       help="seed of the generated house and of the episode, and of the "
                            "random agent (default 0)")
    group.add_argument("--rooms", type=int_from_to(1, 10), default=None,
                       help="number of rooms of the generated house (1-10, default: by seed)")
    group.add_argument("--houses", metavar="FILE", help="ProcTHOR houses .jsonl.gz")
    group.add_argument("--assets", metavar="FILE", help="ProcTHOR asset-database.json")
    group.add_argument("--house-index", type=int_at_least(0), default=None,
                       help="house of --houses to load (default 0)")
    group.add_argument("--episodes", metavar="FILE", help="episode file (Habitat schema)")
    group.add_argument("--episode-id", help="which episode of --episodes to run")
    group.add_argument("--scene-id", metavar="SCENE",
                       help="the scene of --episodes whose episode to run (its scene id or "
                            "the scene file's name, e.g. TEEsavR23oF): where two scenes number "
                            "their episodes alike, --episode-id alone is ambiguous")
    group.add_argument("--recording", metavar="FILE.mkv",
                       help="Azure Kinect recording for --env kinect-playback")
    group.add_argument("--camera-height", type=positive_float, default=None,
                       help="camera height above the floor in metres, for real frames "
                            f"(default {DEFAULT_CAMERA_HEIGHT}; the simulator's is "
                            "sim.camera_height)")
    group.add_argument("--scenes-dir", metavar="DIR",
                       help="--env habitat: the scene dataset root (habitat-lab's "
                            "data/scene_datasets, holding e.g. hm3d_v0.2/)")


@dataclass
class EpisodeSetup:
    house: House | None
    """The built-in simulator's house; None for Habitat, whose scene lives in habitat-sim."""
    episode: ObjectNavEpisode
    env: Env
    has_ground_truth = True
    """Simulated observations carry semantic images (the gt detector and the oracle read
    them); real-data setups (app.real_setup.RealSetup) say False."""

    @property
    def room_lookup(self) -> RoomLookup | None:
        """Ground truth for the oracle stand-in: the room at (x, y); None without a house."""
        return None if self.house is None else house_room_lookup(self.house)

    @property
    def recording_name(self) -> str:
        return f"{self.episode.scene_id}-{self.episode.episode_id}"


def build_episode(args: argparse.Namespace, config: RunConfig) -> EpisodeSetup:
    """The house, the episode and an env ready to reset, or a ValueError naming the problem
    (a RealSetup, without house or ground truth, for ``--env kinect-playback``)."""
    env = chosen_env(args)
    if env == "kinect-playback":
        from app.real_setup import build_kinect_playback

        return build_kinect_playback(args, config)
    if env == "habitat":
        return habitat_episode_setup(args, config)
    if args.episodes:
        return stored_episode_setup(_stored_episode(args), args.houses, args.assets, config)
    goals = _goals(args)
    goal = goals[0]
    house, scene_id = _house_for(args, goals, env)
    made = make_episodes([(scene_id, house)], per_house=1, seed=given_seed(args),
                         categories=[goal], success_distance=config.episode.success_distance,
                         resolution=config.sim.nav_resolution,
                         body_radius=config.sim.body_radius)
    if not made:
        raise ValueError(
            f"no reachable '{goal}' episode in house {house.house_id!r}; try another --seed"
        )
    episode = made[0]
    episode.goal_categories = goals
    episode.info["generator"] = {"num_rooms": args.rooms, "required_categories": goals}
    return EpisodeSetup(house, episode, sim_env(house, config))


def sim_env(house: House, config: RunConfig) -> SimEnv:
    """The built-in simulator for ``house``, once the agent's turn and step are its own."""
    require_matching_body(config, "sim")
    return SimEnv(house, config.sim, success_distance=config.episode.success_distance,
                  success_needs_stop=config.episode.success_needs_stop,
                  success_in_room=config.episode.success_in_room)


def stored_episode_setup(episode: ObjectNavEpisode, houses, assets,
                         config: RunConfig) -> EpisodeSetup:
    """The setup of an episode read from a file: its scene resolved (``houses`` / ``assets``
    for ProcTHOR scenes), a fresh SimEnv. Raises SceneUnavailableError for Habitat scenes."""
    house = resolve_scene(episode, houses, assets)
    return EpisodeSetup(house, episode, sim_env(house, config))


def habitat_episode_setup(args: argparse.Namespace, config: RunConfig) -> EpisodeSetup:
    """A stored episode in a HabitatEnv. The episode's scene files are checked before
    habitat-sim is imported, so that a wrong --scenes-dir is reported as such on machines
    without habitat-sim too."""
    if not args.episodes or not args.scenes_dir:
        raise ValueError("--env habitat needs --episodes FILE and --scenes-dir DIR")
    if config.episode.success_in_room:
        raise ValueError("episode.success_in_room is the built-in simulator's rule; the Habitat "
                         "backend scores with habitat-lab's own view points")
    from effinav.envs.habitat_env import HabitatConfig, HabitatEnv, scene_paths

    episode = _stored_episode(args)
    scene_paths(episode, args.scenes_dir)
    # habitat-sim's agent turns and steps as far as the agent plans with (its settings are
    # not in the run config, so they follow the agent's rather than being checked against it)
    body = HabitatConfig(turn_deg=config.agent.turn_deg, forward_step=config.agent.forward_step)
    return EpisodeSetup(None, episode, HabitatEnv(args.scenes_dir, body))


def _goals(args: argparse.Namespace) -> list[str]:
    """--goals a,b,c (multi-goal) or --goal g, as vocabulary names (ValueError if unknown).
    An empty name is an error, not a skipped item (``bed,,sofa``) or the default goal."""
    goals = getattr(args, "goals", None)
    if goals is not None:
        if args.goal is not None:
            raise ValueError("give either --goal or --goals, not both")
        return [canonical_category(g) for g in comma_names(goals, "--goals")]
    return [canonical_category(given_goal(args.goal))]


def chosen_env(args: argparse.Namespace) -> str:
    """``--env``, or what the other flags ask for: ``--recording`` a Kinect clip, ``--houses``
    alone a ProcTHOR house (both were ignored, and a generated house run, without their
    ``--env``). A flag the env never reads is an error rather than silently dropped."""
    env = getattr(args, "env", None)
    houses, episodes = getattr(args, "houses", None), getattr(args, "episodes", None)
    if env is None:
        env = ("kinect-playback" if getattr(args, "recording", None) else
               "procthor" if houses and not episodes else "sim")
    if env == "sim" and houses and not episodes:
        raise ValueError("--houses loads a ProcTHOR house, which --env sim does not: use "
                         "--env procthor (or leave --env out)")
    if getattr(args, "recording", None) and env != "kinect-playback":
        raise ValueError("--recording plays a Kinect clip, which --env "
                         f"{env} does not: use --env kinect-playback (or leave --env out)")
    if getattr(args, "house_index", None) is not None and env != "procthor":
        raise ValueError("--house-index picks a house of --houses: it needs --env procthor "
                         "(a stored episode names its own house)")
    if getattr(args, "assets", None) and not houses:
        raise ValueError("--assets goes with --houses (a ProcTHOR house needs both): give "
                         "--houses FILE, or leave --assets out")
    if getattr(args, "episode_id", None) is not None and not episodes:
        raise ValueError("--episode-id picks an episode of --episodes FILE, which is not given")
    if getattr(args, "scene_id", None) is not None and not episodes:
        raise ValueError("--scene-id picks a scene of --episodes FILE, which is not given")
    if getattr(args, "scenes_dir", None) and env != "habitat":
        raise ValueError(f"--scenes-dir is where --env habitat finds its scenes; this run's "
                         f"env is {env} (add --env habitat)")
    if getattr(args, "rooms", None) is not None and (env != "sim" or episodes):
        raise ValueError("--rooms sizes the generated house of --env sim; this run's house "
                         "is given, not generated")
    if (getattr(args, "seed", None) is not None and getattr(args, "agent", None) != "random"
            and (env == "kinect-playback" or episodes)):  # habitat needs --episodes
        given = "the Kinect clip" if env == "kinect-playback" else "--episodes"
        raise ValueError(f"--seed draws a house and its start, and {given} gives them; "
                         "leave --seed out (it seeds only the random agent)")
    if getattr(args, "camera_height", None) is not None and env != "kinect-playback":
        raise ValueError("--camera-height is for real frames (--env kinect-playback); a "
                         "simulated camera's height is --set sim.camera_height=H")
    return env


def _house_for(args: argparse.Namespace, goals: list[str], env: str) -> tuple[House, str]:
    if env == "procthor":
        if not args.houses or not args.assets:
            raise ValueError("--env procthor needs --houses FILE and --assets FILE")
        from effinav.sim.procthor import load_procthor_house

        index = args.house_index or 0
        house = load_procthor_house(Path(args.houses), index, Path(args.assets))
        missing = [g for g in goals if g not in house.categories()]
        if missing:
            present = ", ".join(sorted(house.categories()))
            raise ValueError(f"ProcTHOR house {index} has no {missing}; it has: {present}")
        return house, procthor_scene_id(args.houses, index)
    from effinav.sim.procedural import generate_house

    seed = given_seed(args)
    house = generate_house(seed, num_rooms=args.rooms, required_categories=tuple(goals))
    return house, generated_scene_id(seed)


def _stored_episode(args: argparse.Namespace) -> ObjectNavEpisode:
    from effinav.episodes.habitat_files import read_episodes

    episodes = read_episodes(Path(args.episodes))
    if not episodes:
        raise ValueError(f"episode file {args.episodes} holds no episodes")
    scene = getattr(args, "scene_id", None)
    if scene is not None:
        in_scene = [e for e in episodes if scene in (e.scene_id, scene_name(e.scene_id))]
        if not in_scene:
            raise ValueError(f"--scene-id {scene}: no episode of {args.episodes} is in that "
                             f"scene (it names scenes like {episodes[0].scene_id})")
        episodes = in_scene
    if args.episode_id is None:
        return episodes[0]
    found = [e for e in episodes if e.episode_id == str(args.episode_id)]
    if not found:
        where = f" scene {scene}" if scene is not None else ""
        raise ValueError(f"episode id {args.episode_id!r} is not in {args.episodes}{where} "
                         f"({len(episodes)} episodes, ids {episodes[0].episode_id}..)")
    if len(found) > 1:
        names = ", ".join(sorted({scene_name(e.scene_id) for e in found}))
        raise ValueError(f"episode id {args.episode_id!r} is in {len(found)} scenes of "
                         f"{args.episodes} ({names}): add --scene-id to say which")
    return found[0]


def scene_name(scene_id: str) -> str:
    """A scene's short name: its file's name without extensions (``TEEsavR23oF`` for
    ``hm3d_v0.2/minival/00800-TEEsavR23oF/TEEsavR23oF.basis.glb``); a scene id without a
    file part (``generated/5``, a ProcTHOR house's) is its own name."""
    name = Path(scene_id).name
    return name.split(".")[0] if "." in name else scene_id
