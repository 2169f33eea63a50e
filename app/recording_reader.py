"""Read an effinav recording back with Rerun's own chunk reader: the .rrd is the only record.

``effinav inspect``, ``compare`` and the tests all go through here, so what they report is what
the viewer shows, never a side file that could disagree with it. A file whose writer was
killed has no footer and may end in a torn message: it is read up to its last whole message
(``Recording.truncated`` says so), which is how a crashed run is still debuggable.

The episode-level readers (exchanges, events, outcome, actions, images) follow the entity
paths app/logger.py writes; DESIGN.md's "Rerun conventions" lists them.
"""

from __future__ import annotations

import json
import struct
import tempfile
import warnings
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
from rerun.chunk import Chunk, RrdReader

from app.choice_costs import choice_costs

ROW_ID = "rerun.controls.RowId"
STEP = "step"
STREAM_HEADER_BYTES = 12
"""An .rrd file starts with "RRF2", the SDK version and the encoding options (4 bytes each);
then come messages, each a (kind, length) pair of little-endian u64 and its payload."""


def whole_messages_end(data: bytes) -> int:
    """Where the last whole message of an .rrd file ends: a writer killed mid-message leaves
    a torn tail that Rerun's reader refuses, while everything before it is intact."""
    offset = STREAM_HEADER_BYTES
    while offset + 16 <= len(data):
        kind, length = struct.unpack_from("<QQ", data, offset)
        if kind == 0 or offset + 16 + length > len(data):  # 0: end of stream, footer follows
            break
        offset += 16 + length
    return offset


def is_torn(path: Path) -> bool:
    """Whether Rerun's reader refuses ``path`` for a message cut short at its end."""
    try:
        _open(path)
    except RuntimeError as exc:
        if _torn(exc):
            return True
        raise
    return False


def _torn(exc: RuntimeError) -> bool:
    return "exceeds file size" in str(exc)


def _open(path: Path) -> tuple[RrdReader, list]:
    """The reader and its recording stores (scanning the file when it has no footer). A file
    that is no recording at all is a ValueError naming it; a torn one raises Rerun's
    RuntimeError, which the callers recover from (:func:`_torn`)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "no footer": expected of a killed run
        try:
            reader = RrdReader(path)
            return reader, reader.recordings()
        except RuntimeError as exc:
            if _torn(exc):
                raise
            raise ValueError(f"{path} is not a readable Rerun recording ({exc})") from None


def whole_messages_copy(path: Path, folder: Path) -> Path:
    """A copy of ``path`` in ``folder`` that ends after its last whole message."""
    data = path.read_bytes()
    copy = folder / path.name
    copy.write_bytes(data[:whole_messages_end(data)])
    return copy


@dataclass(frozen=True)
class Row:
    """One logged row of one entity: its step (None when static), its log order, its data."""

    step: int | None
    order: bytes
    """The row id: row ids grow in log order across all entities of a recording."""
    batch: pa.RecordBatch
    index: int

    def values(self, component: str) -> list | None:
        """The instances of ``component`` (e.g. ``"TextLog:text"``) in this row, or None."""
        if component not in self.batch.schema.names:
            return None
        return self.batch.column(component)[self.index].as_py()

    def first(self, component: str):
        """The first instance of ``component``, or None."""
        values = self.values(component)
        return values[0] if values else None

    def blob(self, component: str = "EncodedImage:blob") -> bytes | None:
        """An encoded image's bytes, read from Arrow buffers (as_py would make int lists)."""
        if component not in self.batch.schema.names:
            return None
        cell = self.batch.column(component)[self.index]
        if not cell.is_valid or len(cell.values) == 0:
            return None
        return cell.values[0].values.to_numpy(zero_copy_only=False).tobytes()


class Recording:
    """The first recording store of an .rrd file, indexed by entity path (no leading '/').

    ``content`` restricts what is loaded to entity path filters (e.g. ``["/vlm/**"]``), so
    a summary need not hold every depth and segmentation image of a long run in memory.
    """

    def __init__(self, path: str | Path, content: list[str] | None = None) -> None:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no recording at {path}")
        self.path = path
        self.truncated: str | None = None
        try:
            self._load(path, content)
        except RuntimeError as exc:
            if not _torn(exc):
                raise
            with tempfile.TemporaryDirectory() as tmp:
                whole = whole_messages_copy(path, Path(tmp))
                self.truncated = (f"torn message after byte {whole.stat().st_size} of "
                                  f"{path.stat().st_size}")
                self._load(whole, content)

    def _load(self, source: Path, content: list[str] | None) -> None:
        reader, stores = _open(source)
        if not stores:
            raise ValueError(f"{self.path} holds no readable recording")
        self.application_id = stores[0].application_id
        self.recording_id = stores[0].recording_id
        self.has_blueprint = bool(reader.blueprints())
        self._chunks: dict[str, list[Chunk]] = defaultdict(list)
        self._batches: dict[str, list[pa.RecordBatch]] = {}
        stream = reader.stream(store=stores[0])
        if content is not None:
            stream = stream.filter(content=content)
        for chunk in stream:
            self._chunks[chunk.entity_path.lstrip("/")].append(chunk)

    def chunks(self) -> list[Chunk]:
        """Every chunk, as Rerun read it (for re-logging elsewhere, as compare does)."""
        return [chunk for entity in sorted(self._chunks) for chunk in self._chunks[entity]]

    def _entity_batches(self, entity: str) -> list[pa.RecordBatch]:
        if entity not in self._batches:
            self._batches[entity] = [c.to_record_batch() for c in self._chunks.get(entity, [])]
        return self._batches[entity]

    def entities(self) -> list[str]:
        return sorted(self._chunks)

    def archetypes(self, entity: str) -> set[str]:
        """Short archetype names logged at ``entity`` (``EncodedImage``, ``Points2D`` ...)."""
        names = set()
        for batch in self._entity_batches(entity):
            for field in batch.schema:
                archetype = (field.metadata or {}).get(b"rerun:archetype")
                if archetype:
                    names.add(archetype.decode().removeprefix("rerun.archetypes."))
        return names

    def rows(self, entity: str) -> list[Row]:
        """Every row of ``entity``: static rows first, then in step and log order."""
        rows = []
        for batch in self._entity_batches(entity):
            steps = batch.column(STEP).to_pylist() if STEP in batch.schema.names else None
            orders = batch.column(ROW_ID).to_pylist()
            for index, order in enumerate(orders):
                rows.append(Row(steps[index] if steps else None, order, batch, index))
        rows.sort(key=lambda row: (row.step is not None, row.step or 0, row.order))
        return rows

    def steps(self) -> list[int]:
        """The steps that have a camera frame: one per observation the agent acted on."""
        return sorted({row.step for row in self.rows("camera/rgb") if row.step is not None})


def outcome(recording: Recording) -> dict | None:
    """The static episode/outcome document, or None (a run killed before it ended)."""
    return _json_document(recording, "episode/outcome")


def episode_info(recording: Recording) -> dict | None:
    """The static episode/info document (episode_id, scene_id, goal, agent, config), logged
    before the first step; None in a recording without one."""
    return _json_document(recording, "episode/info")


def vlm_text(asked: dict | None) -> str | None:
    """The VLM a recording says answered it, in words (``replay:a.jsonl, handing over to
    oracle:0.3``); None when it asked none, or was made before recordings said."""
    if not asked:
        return None
    then = f", handing over to {asked['vlm_then']}" if asked.get("vlm_then") else ""
    model = f", model {asked['vlm_model']}" if asked.get("vlm_model") else ""
    return f"{asked['vlm']}{then}{model}"


def _json_document(recording: Recording, entity: str) -> dict | None:
    for row in reversed(recording.rows(entity)):
        text = row.first("TextDocument:text")
        if text:
            return json.loads(text)
    return None


def actions(recording: Recording) -> dict[int, str]:
    """step -> the action taken at that step (``move_forward``, ``turn_left`` ...)."""
    return {row.step: row.first("TextLog:text") for row in recording.rows("agent/action")
            if row.step is not None}


def events(recording: Recording) -> list[dict]:
    """Every anomaly and notable event, in log order: step, kind, level, message."""
    found = []
    for row in recording.rows("events"):
        kinds = row.values("Event:kind") or []
        levels = row.values("Event:level") or ["WARN"] * len(kinds)
        messages = row.values("Event:message") or [""] * len(kinds)
        for kind, level, message in zip(kinds, levels, messages, strict=False):
            found.append({"step": row.step, "kind": kind, "level": level, "message": message})
    return found


def not_offered(recording: Recording) -> list[dict]:
    """Every candidate region dropped before the VLM was asked, in step order: step, region
    number, why (``explored``, ``unreachable``, ``no map cell``) and the view it lay in
    (``ahead`` or a look-around direction). Explored pruning makes no event, and the camera
    overlay shows the view ahead only, so this is where all of them can be read."""
    found = []
    for row in recording.rows("agent/not_offered"):
        columns = [row.values(f"NotOffered:{name}") or [] for name in ("region", "why", "view")]
        for region, why, view in zip(*columns, strict=True):
            found.append({"step": row.step, "region": region, "why": why, "view": view})
    return found


def choices(recording: Recording) -> list[dict]:
    """Every exploration target the agent chose (``agent/choice``), in step order, with what
    the search moves up to the next choice did (``driven_m``, ``progress_m``, ``excess_m``),
    counted by app.choice_costs from the recording's own ``metrics/path_length`` (the true
    path in the simulator, odometry on a robot) and ``metrics/distance_to_goal`` curves.
    They are recomputed rather than read from ``agent/choice/cost``, which a recording cut
    short or made before it existed lacks. A recording from before choices were logged has
    none."""
    found = [{"step": row.step, "choice": row.first("Choice:choice"),
              "fallback": bool(row.first("Choice:fallback"))}
             for row in recording.rows("agent/choice") if row.step is not None]
    costs = choice_costs([c["step"] for c in found],
                         _scalars_by_step(recording, "metrics/path_length"),
                         _scalars_by_step(recording, "metrics/distance_to_goal"),
                         dict(mode_changes(recording)))
    return [{**choice, **cost} for choice, cost in zip(found, costs, strict=True)]


def by_excess(chosen: list[dict]) -> list[dict]:
    """The choices of :func:`choices` whose excess is known, largest first (ties in step
    order): the one ranking inspect and compare share."""
    return sorted((c for c in chosen if c["excess_m"] is not None),
                  key=lambda c: (-c["excess_m"], c["step"]))


def choices_logged(recording: Recording) -> bool:
    """False for a recording whose agent explored but that holds no ``agent/choice`` row: one
    made before choices were logged, where an empty list would say the agent chose nothing."""
    return bool(recording.rows("agent/choice")) or all(
        mode != "explore" for _, mode in mode_changes(recording))


def _scalars_by_step(recording: Recording, entity: str) -> dict[int, float]:
    return {row.step: row.first("Scalars:scalars") for row in recording.rows(entity)
            if row.step is not None}


def mode_changes(recording: Recording) -> list[tuple[int, str]]:
    """(step, mode) of every change of the agent's mode, in step order."""
    return [(row.step, row.first("StateChange:state")) for row in recording.rows("agent/mode")
            if row.step is not None]


def vlm_modules(recording: Recording) -> list[str]:
    """Modules that asked the VLM (``ego``, ``check``, ``detect`` ...)."""
    return sorted({e.split("/")[1] for e in recording.entities()
                   if e.startswith("vlm/") and e.endswith("/answer")})


def exchanges(recording: Recording) -> list[dict]:
    """Every VLM exchange in the order asked, with its prompt, step and ``number`` (1 for
    the first asked: how ``effinav inspect`` lists them and ``--change`` names one).

    Each exchange logged one prompt row and one answer row on its module's entities, so the
    n-th answer of a module pairs with its n-th prompt.
    """
    found = []
    for module in vlm_modules(recording):
        prompts = recording.rows(f"vlm/{module}/prompt")
        for index, row in enumerate(recording.rows(f"vlm/{module}/answer")):
            record = json.loads(row.first("TextDocument:text") or "{}")
            prompt = prompts[index].first("TextDocument:text") if index < len(prompts) else None
            found.append((row.order, {"step": row.step, "module": module, **record,
                                      "prompt": prompt}))
    ordered = [record for _, record in sorted(found, key=lambda item: item[0])]
    return [{"number": number, **record} for number, record in enumerate(ordered, 1)]


def vlm_images(recording: Recording, step: int) -> list[tuple[str, bytes]]:
    """(name, JPEG bytes) of every image sent to the VLM at ``step``, in the order sent;
    names are ``<module>_<n>`` with n counting that module's images in the step."""
    found = []
    for entity in recording.entities():
        parts = entity.split("/")
        if len(parts) == 3 and parts[0] == "vlm" and parts[2].startswith("image"):
            for row in recording.rows(entity):
                if row.step == step and (blob := row.blob()) is not None:
                    found.append((row.order, parts[1], blob))
    found.sort()
    counts: dict[str, int] = defaultdict(int)
    named = []
    for _, module, blob in found:
        counts[module] += 1
        named.append((f"{module}_{counts[module]}", blob))
    return named


def camera_rgb(recording: Recording, step: int) -> bytes | None:
    """The JPEG of the camera frame the agent acted on at ``step``."""
    for row in recording.rows("camera/rgb"):
        if row.step == step:
            return row.blob()
    return None


def last_scalar(recording: Recording, entity: str) -> float | None:
    """The latest value of a Scalars entity, e.g. ``metrics/path_length``."""
    rows = recording.rows(entity)
    return rows[-1].first("Scalars:scalars") if rows else None
