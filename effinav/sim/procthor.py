"""ProcTHOR houses (the JSON of ProcTHOR-10k / -100k / -Objaverse) as effinav houses.

Frames. ProcTHOR is Unity's: left-handed, y up, a person facing +z has +x on their right.
Ours is right-handed, z up, and a person facing +y has +x on their right. So ProcTHOR
``(x, y, z)`` becomes our ``(x, z, y)``: the axes swap, but because one frame is left-handed
and the other right-handed the house is *not* mirrored; a view rendered here shows what
AI2-THOR shows. Unity's positive rotation about y turns +z towards +x, clockwise seen from
above, so a ProcTHOR rotation of ``r`` degrees is our yaw ``-radians(r)`` for a box (its local
x axis), and the agent, which looks along its local +z, gets yaw ``pi/2 - radians(r)``.

Geometry. ProcTHOR walls are planes on the room boundary, one per room side plus
``wall|exterior|...`` for the outside. Each becomes a box of half the wall thickness on its
own side of the boundary (the room's side for room walls, outside for exterior walls), so two
faces make one wall and each shows its own room's colour. Door and window ``holePolygon`` s
are measured along ``wall0`` from its first corner (as ProcTHOR's generator writes them, and
as object placement around the doors confirms) and cut every wall face they lie on.
Walls marked ``empty`` (open plan) are left out. Closed doors (``openness`` 0: ProcTHOR's
doors to the outside) cut no hole, so the agent stays inside. Objects and their nested
``children`` become boxes sized by the asset database's ``boundingBox``; an object whose
asset has no size there (Objaverse assets) is skipped and counted.
"""

from __future__ import annotations

import gzip
import json
import math
import warnings
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np

from effinav.jsonlines import json_lines
from effinav.polygon import distance_to_edges, distance_to_polygon
from effinav.sim import categories as cat
from effinav.sim.house import Box, House, HouseObject, Room, Wall
from effinav.sim.walls import Opening, wall_pieces

WALL_THICKNESS = 0.1
"""Full thickness of a wall (ProcTHOR walls are planes; half goes to each face)."""


def load_asset_sizes(path: str | Path) -> dict[str, tuple[float, float, float]]:
    """assetId -> full bounding box size (x, y, z) in ProcTHOR's frame, metres."""
    return {a["assetId"]: a["size"] for a in _read_assets(path)}


def load_asset_types(path: str | Path) -> dict[str, str]:
    """assetId -> ProcTHOR objectType (houses of ProcTHOR-10k do not repeat it per object)."""
    return {a["assetId"]: a["objectType"] for a in _read_assets(path)}


def _read_assets(path: str | Path) -> list[dict]:
    path = Path(path)
    try:
        database = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ValueError(f"{path}: not valid JSON ({error})") from None
    if not isinstance(database, dict):
        raise ValueError(f"{path}: expected an object of objectType -> assets")
    assets = []
    for object_type, entries in database.items():
        for i, entry in enumerate(_list(entries, f"{path}: {object_type}")):
            where = f"{path}: {object_type}[{i}]"
            box = _field(entry, "boundingBox", where)
            assets.append({
                "assetId": str(_field(entry, "assetId", where)),
                "objectType": str(entry.get("objectType", object_type)),
                "size": tuple(_number(box, k, f"{where}.boundingBox") for k in "xyz"),
            })
    return assets


def read_procthor_houses(path: str | Path) -> Iterator[dict]:
    """The houses of a JSON-lines file (plain or .gz), or of a single .json (a house or a
    list of houses). A file that is not text (a torn download, a binary) is a ValueError
    naming it, as a line that is not JSON is."""
    path = Path(path)
    opener = gzip.open if path.suffix == ".gz" else open
    single = path.name.removesuffix(".gz").endswith(".json")
    with opener(path, "rt", encoding="utf-8") as f:
        try:
            yield from _houses_in(f, path, single)
        except (EOFError, gzip.BadGzipFile, UnicodeDecodeError) as error:
            kind = "gzipped UTF-8 text" if path.suffix == ".gz" else "UTF-8 text"
            raise ValueError(f"{path}: not readable as {kind} ({error})") from None


def _houses_in(f, path: Path, single: bool) -> Iterator[dict]:
    if single:
        try:
            data = json.load(f)
        except json.JSONDecodeError as error:
            raise ValueError(f"{path}: not valid JSON ({error})") from None
        houses = data if isinstance(data, list) else [data]
        for i, house in enumerate(houses):
            yield _house_dict(house, f"{path}: house {i}")
        return
    for line_number, house in json_lines(f, path):
        yield _house_dict(house, f"{path}:{line_number}")


def load_procthor_house(
    path: str | Path, index: int = 0, assets_path: str | Path | None = None,
) -> House:
    """House number ``index`` (from 0) of a ProcTHOR file. The asset database defaults to
    ``asset-database.json`` beside the houses file."""
    path = Path(path)
    if assets_path is None:
        assets_path = path.parent / "asset-database.json"
    if index < 0:
        raise ValueError(f"{path}: house index must be >= 0, got {index}")
    count = 0
    for i, data in enumerate(read_procthor_houses(path)):
        count = i + 1
        if i == index:
            stem = path.name.split(".")[0]
            return house_from_procthor(
                data, load_asset_sizes(assets_path), f"{stem}-{index}",
                asset_types=load_asset_types(assets_path),
            )
    raise ValueError(f"{path}: house index {index} is out of range, the file holds {count}")


def house_from_procthor(
    data: Mapping, asset_sizes: Mapping[str, tuple[float, float, float]], house_id: str,
    asset_types: Mapping[str, str] | None = None,
) -> House:
    """Convert one ProcTHOR house. Object types come from each object's ``objectType`` or,
    where absent (ProcTHOR-10k), from ``asset_types`` (see load_asset_types)."""
    where = f"house {house_id}"
    data = _house_dict(data, where)
    rooms, room_ids = _rooms(_list(_field(data, "rooms", where), f"{where}: rooms"), where)
    polygons = {r.room_id: r.polygon for r in rooms}

    walls_json = _list(_field(data, "walls", where), f"{where}: walls")
    bases = {}
    for i, wall in enumerate(walls_json):
        wall_id = str(_field(wall, "id", f"{where}: walls[{i}]"))
        bases[wall_id] = _wall_base(wall, f"{where}, wall {wall_id!r}")
    openings = []
    for kind in ("doors", "windows"):
        for i, hole in enumerate(_list(data.get(kind, []), f"{where}: {kind}")):
            label = hole.get("id", i) if isinstance(hole, Mapping) else i
            opening = _opening(hole, bases, f"{where}, {kind[:-1]} {label!r}")
            if opening is not None:
                openings.append(opening)

    walls = _wall_faces(walls_json, bases, room_ids, polygons, openings, where)
    wall_height = max((height for _, _, height in bases.values()), default=House.wall_height)

    objects: list[HouseObject] = []
    source_ids: dict[int, str] = {}
    skipped = _objects(
        _list(data.get("objects", []), f"{where}: objects"), asset_sizes, asset_types or {},
        polygons, objects, source_ids, where,
    )
    if skipped:
        warnings.warn(
            f"{where}: skipped {skipped} objects whose assetId has no size in the asset "
            "database (Objaverse assets, for example)", stacklevel=2,
        )
    return House(
        house_id=house_id, rooms=rooms, walls=walls, objects=objects,
        wall_height=wall_height, start=_agent_start(data, where),
        metadata={
            "source": "procthor", "skipped_objects": skipped,
            "room_ids": dict(room_ids),
            "object_ids": source_ids,
        },
    )


# -- parts -----------------------------------------------------------------------------------

def _rooms(rooms_json: list, where: str) -> tuple[list[Room], dict[str, int]]:
    rooms, ids = [], {}
    for i, room in enumerate(rooms_json):
        here = f"{where}, rooms[{i}]"
        key = str(_field(room, "id", here))
        here = f"{where}, room {key!r}"
        try:
            room_type = cat.room_type(str(_field(room, "roomType", here)))
        except ValueError as error:
            raise ValueError(f"{here}: {error}") from None
        corners = _list(_field(room, "floorPolygon", here), f"{here}: floorPolygon")
        if len(corners) < 3:
            raise ValueError(f"{here}: floorPolygon has {len(corners)} corners, needs >= 3")
        polygon = np.array([_xz(p, f"{here}: floorPolygon[{j}]") for j, p in enumerate(corners)])
        ids[key] = i
        rooms.append(Room(i, room_type, polygon))
    return rooms, ids


def _wall_base(wall: Mapping, where: str) -> tuple[np.ndarray, np.ndarray, float]:
    """Floor start and end of a wall (its first corner and the other end) and its height."""
    corners = _list(_field(wall, "polygon", where), f"{where}: polygon")
    if len(corners) != 4:
        raise ValueError(f"{where}: polygon has {len(corners)} corners, expected 4")
    points = [_xz(p, f"{where}: polygon[{j}]") for j, p in enumerate(corners)]
    heights = [_number(p, "y", f"{where}: polygon[{j}]") for j, p in enumerate(corners)]
    start = points[0]
    end = next((p for p in points[1:] if np.linalg.norm(p - start) > 1e-6), None)
    if end is None:
        raise ValueError(f"{where}: polygon has no length along the floor")
    return start, end, max(heights) - min(heights)


def _wall_faces(
    walls_json: list, bases: Mapping, room_ids: Mapping[str, int], polygons: Mapping,
    openings: list[Opening], where: str,
) -> list[Wall]:
    """Each wall as boxes of half the thickness on its own side, holes cut; open-plan walls
    (``empty``) left out."""
    half = WALL_THICKNESS / 2.0
    walls = []
    for wall in walls_json:
        wall_id = str(wall["id"])
        if wall.get("empty", False):
            continue
        room_key = str(_field(wall, "roomId", f"{where}, wall {wall_id!r}"))
        if room_key not in room_ids:
            raise ValueError(f"{where}, wall {wall_id!r}: roomId {room_key!r} is no room")
        room_id = room_ids[room_key]
        exterior = wall_id.startswith("wall|exterior")
        start, end, height = bases[wall_id]
        side = _room_side(start, end, polygons[room_id]) * (-1.0 if exterior else 1.0)
        for box in wall_pieces(start, end, height, half, side * half / 2.0, openings):
            walls.append(Wall(box, -1 if exterior else room_id))
    return walls


def _opening(hole: Mapping, bases: Mapping, where: str) -> Opening | None:
    """The floor segment and heights of a door or window; None for a closed door."""
    if hole.get("openness", 1) == 0:
        return None
    wall_id = _field(hole, "wall0", where)
    if wall_id not in bases:
        raise ValueError(f"{where}: wall0 {wall_id!r} is no wall of the house")
    corners = _list(_field(hole, "holePolygon", where), f"{where}: holePolygon")
    if len(corners) < 2:
        raise ValueError(f"{where}: holePolygon has {len(corners)} corners, needs 2")
    along = [_number(p, "x", f"{where}: holePolygon[{j}]") for j, p in enumerate(corners)]
    up = [_number(p, "y", f"{where}: holePolygon[{j}]") for j, p in enumerate(corners)]
    start, end, _ = bases[wall_id]
    u = (end - start) / np.linalg.norm(end - start)
    a, b = start + u * min(along), start + u * max(along)
    return Opening(tuple(a), tuple(b), min(up), max(up))


def _room_side(start: np.ndarray, end: np.ndarray, polygon: np.ndarray) -> float:
    """+1 when the room lies to the left of start -> end, else -1."""
    u = (end - start) / np.linalg.norm(end - start)
    probe = (start + end) / 2.0 + np.array([-u[1], u[0]]) * WALL_THICKNESS
    return 1.0 if float(distance_to_polygon(probe, polygon)) == 0.0 else -1.0


def _objects(
    objects_json: list, asset_sizes: Mapping, asset_types: Mapping, polygons: Mapping,
    out: list[HouseObject], source_ids: dict[int, str], where: str,
) -> int:
    """Append the objects (children included) to ``out``; return how many had no size."""
    skipped = 0
    for i, obj in enumerate(objects_json):
        object_id = str(obj.get("id", i)) if isinstance(obj, Mapping) else str(i)
        here = f"{where}, object {object_id!r}"
        asset_id = _field(obj, "assetId", here)
        size = asset_sizes.get(asset_id)
        if size is None:
            skipped += 1
        else:
            out.append(_house_object(obj, size, asset_types, polygons, len(out) + 1, here))
            source_ids[len(out)] = object_id
        children = _list(obj.get("children", []), f"{here}: children")
        skipped += _objects(children, asset_sizes, asset_types, polygons, out, source_ids,
                            where)
    return skipped


def _house_object(
    obj: Mapping, size: tuple[float, float, float], asset_types: Mapping, polygons: Mapping,
    instance_id: int, where: str,
) -> HouseObject:
    position = _field(obj, "position", where)
    x, height, y = (_number(position, k, f"{where}: position") for k in "xyz")
    rotation = obj.get("rotation", {"y": 0.0})
    yaw = -math.radians(_number(rotation, "y", f"{where}: rotation"))
    sx, sy, sz = size
    box = _off_the_wall(Box((x, y, height), (sx, sz, sy), math.atan2(math.sin(yaw), math.cos(yaw))),
                        polygons)
    source_type = str(obj.get("objectType") or asset_types.get(obj["assetId"], ""))
    category = cat.PROCTHOR_OBJECT_TYPES.get(source_type, cat.GENERIC_CATEGORY)
    room_id = next(
        (rid for rid, poly in polygons.items() if float(distance_to_polygon((x, y), poly)) == 0),
        -1,
    )
    return HouseObject(instance_id, category, box, room_id, source_type)


def _off_the_wall(box: Box, polygons: Mapping) -> Box:
    """A wall-mounted object (a painting, a mirror) hangs on ProcTHOR's wall plane, which has no
    thickness; our walls are WALL_THICKNESS thick and would swallow it whole, so no camera
    could ever see it. Move such a thin object along its thin axis until its back touches the
    wall's face. Its front is its local +y (+z in ProcTHOR): on all 174 paintings of
    houses-train that side is inside the house. Thicker objects, and thin ones standing clear
    of every wall, are left where they are."""
    sx, sy, _ = box.size
    thin = min(sx, sy)
    clear = WALL_THICKNESS / 2.0 + thin / 2.0
    centre = np.asarray(box.center[:2], dtype=np.float64)
    if thin > WALL_THICKNESS or not polygons:
        return box
    if min(float(distance_to_edges(centre, poly)) for poly in polygons.values()) >= clear:
        return box
    yaw = box.yaw if sy <= sx else box.yaw - math.pi / 2.0
    front = np.array([-math.sin(yaw), math.cos(yaw)])
    for normal in (front, -front):
        moved = centre + normal * (clear + 0.005)
        if any(float(distance_to_polygon(moved, poly)) == 0 for poly in polygons.values()) \
                and min(float(distance_to_edges(moved, poly))
                        for poly in polygons.values()) >= clear:
            return Box((float(moved[0]), float(moved[1]), box.center[2]), box.size, box.yaw)
    return box


def _agent_start(data: Mapping, where: str) -> tuple[float, float, float] | None:
    metadata = data.get("metadata", {})
    agent = metadata.get("agent") if isinstance(metadata, Mapping) else None
    if agent is None:
        return None
    here = f"{where}: metadata.agent"
    position = _field(agent, "position", here)
    x, y = _number(position, "x", f"{here}.position"), _number(position, "z", f"{here}.position")
    turn = math.radians(_number(agent.get("rotation", {"y": 0.0}), "y", f"{here}.rotation"))
    yaw = math.pi / 2.0 - turn
    return x, y, math.atan2(math.sin(yaw), math.cos(yaw))


# -- validation ------------------------------------------------------------------------------

def _house_dict(data, where: str) -> Mapping:
    if not isinstance(data, Mapping):
        raise ValueError(f"{where}: expected a house object, got {type(data).__name__}")
    return data


def _field(obj, key: str, where: str):
    if not isinstance(obj, Mapping):
        raise ValueError(f"{where}: expected an object with {key!r}, got {type(obj).__name__}")
    if key not in obj:
        raise ValueError(f"{where}: missing field {key!r}")
    return obj[key]


def _list(value, where: str) -> list:
    if not isinstance(value, list):
        raise ValueError(f"{where}: expected a list, got {type(value).__name__}")
    return value


def _number(obj, key: str, where: str) -> float:
    value = _field(obj, key, where)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{where}.{key}: expected a number, got {value!r}")
    return float(value)


def _xz(point, where: str) -> np.ndarray:
    """A ProcTHOR floor point (x, z) as our (x, y)."""
    return np.array([_number(point, "x", where), _number(point, "z", where)])
