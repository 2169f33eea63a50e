"""Scene ids, and turning an episode's scene id back into a House.

Conventions:

* ``generated/<seed>``: ``effinav.sim.procedural.generate_house(seed, **info["generator"])``;
  the episode keeps the generator arguments so that the same house comes back.
* ``procthor/<houses file name>/<index>``: house ``index`` of a ProcTHOR houses file; the
  caller says where the houses file and the asset database are.
* anything else (``hm3d_v0.2/.../X.basis.glb``, ``mp3d/...``): a Habitat scene mesh, which the
  built-in simulator cannot load.
"""

from __future__ import annotations

from pathlib import Path, PurePosixPath

from effinav.episodes.model import ObjectNavEpisode
from effinav.sim.house import House

GENERATED = "generated"
PROCTHOR = "procthor"


class SceneUnavailableError(RuntimeError):
    """The episode's scene cannot be built by the built-in simulator."""


def generated_scene_id(seed: int) -> str:
    return f"{GENERATED}/{int(seed)}"


def procthor_scene_id(houses_path, index: int) -> str:
    return f"{PROCTHOR}/{Path(houses_path).name}/{int(index)}"


def resolve_scene(
    episode: ObjectNavEpisode, procthor_houses=None, procthor_assets=None
) -> House:
    """The House an episode runs in.

    ``procthor_houses`` is the houses file, or a folder holding it under the name in the scene
    id; ``procthor_assets`` is the asset database. Raises SceneUnavailableError for Habitat
    scenes and for ProcTHOR scenes whose files were not given, ValueError for a malformed id.
    """
    scene_id = episode.scene_id
    parts = PurePosixPath(scene_id).parts
    if parts and parts[0] == GENERATED:
        if len(parts) != 2 or not parts[1].lstrip("-").isdigit():
            raise ValueError(f"episode {episode.episode_id!r}: scene_id {scene_id!r} is not "
                             f"'{GENERATED}/<seed>'")
        from effinav.sim.procedural import generate_house

        generator = dict(episode.info.get("generator") or {})
        generator["required_categories"] = tuple(generator.get("required_categories") or ())
        return generate_house(int(parts[1]), **generator)
    if parts and parts[0] == PROCTHOR:
        if len(parts) != 3 or not parts[2].isdigit():
            raise ValueError(f"episode {episode.episode_id!r}: scene_id {scene_id!r} is not "
                             f"'{PROCTHOR}/<houses file name>/<index>'")
        houses = _procthor_file(scene_id, parts[1], procthor_houses, procthor_assets)
        from effinav.sim.procthor import load_procthor_house

        return load_procthor_house(houses, int(parts[2]), Path(procthor_assets))
    raise SceneUnavailableError(
        f"scene {scene_id!r} (episode {episode.episode_id!r}) is a Habitat scene: its mesh is not "
        "available to the built-in simulator, which runs only 'generated/<seed>' and "
        "'procthor/<file>/<index>' scenes. Run it with the Habitat backend: --env habitat "
        "--scenes-dir DIR, with habitat-sim installed (conda install habitat-sim -c aihabitat; "
        "pip install 'effinav[habitat]' adds habitat-lab)."
    )


def require_procthor_files(episodes, procthor_houses=None, procthor_assets=None) -> None:
    """Raise SceneUnavailableError, as ``resolve_scene`` would, when the ProcTHOR houses file
    or asset database that episodes' scenes need was not given, does not exist or is another
    file: a mistake in the arguments, which an evaluation should report before it starts
    rather than as one error line per episode. Checks each houses file once, reads no house;
    other scenes are left to ``resolve_scene``."""
    checked: set[str] = set()
    for episode in episodes:
        parts = PurePosixPath(episode.scene_id).parts
        if len(parts) == 3 and parts[0] == PROCTHOR and parts[1] not in checked:
            _procthor_file(episode.scene_id, parts[1], procthor_houses, procthor_assets)
            checked.add(parts[1])


def _procthor_file(scene_id: str, name: str, houses, assets) -> Path:
    if houses is None or assets is None:
        raise SceneUnavailableError(
            f"scene {scene_id!r} needs the ProcTHOR houses file {name!r} and the asset database: "
            "pass --houses FILE (or a folder holding it) and --assets asset-database.json"
        )
    path = Path(houses)
    if path.is_dir():
        path = path / name
    if path.name != name:
        raise SceneUnavailableError(
            f"scene {scene_id!r} comes from houses file {name!r}, but {str(houses)!r} was given"
        )
    if not path.exists():
        raise SceneUnavailableError(f"scene {scene_id!r}: houses file {str(path)!r} does not exist")
    if not Path(assets).is_file():
        raise SceneUnavailableError(f"scene {scene_id!r}: asset database {str(assets)!r} "
                                    "does not exist")
    return path
