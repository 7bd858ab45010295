"""Reading, validating and writing R2R-CE episode and ground-truth files (DESIGN.md, "Episode files").

``{split}.json.gz`` holds ``{"episodes": [...], "instruction_vocab": {...}}``; ``{split}_gt.json.gz``
holds ``{episode_id: {"locations", "actions", "forward_steps"}}``. Both may also be plain ``.json``
(a file is read as gzip when it starts with the gzip magic bytes, and written gzip-compressed when its
name ends in ``.gz``).

Reading is strict: the first problem raises ``EpisodeFormatError`` naming the file, the episode id
(or ``at index N`` when the id itself is bad) and the field, e.g. ``goals[0].position``. Reading a real
R2R-CE file and writing it back gives the same decoded JSON: unknown episode keys are kept in
``Episode.extra``, unknown vocabulary keys in ``Vocabulary.extra``, absent optional fields stay absent.
Numbers are written as floats, so an ``0`` in a quaternion comes back as ``0.0`` (an equal value).

Writing validates what it writes with the same rules, and is atomic: the file is written next to its
destination under a temporary name and moved into place with ``os.replace``.
"""

from __future__ import annotations

import gzip
import json
import math
import os
import zlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from dreamwalker.data.schema import Episode, EpisodeSet, Goal, GroundTruth, Instruction
from dreamwalker.data.vocab import vocabulary_from_dict, vocabulary_to_dict
from dreamwalker.errors import EpisodeFormatError
from dreamwalker.paths import atomic_write_bytes

PathLike = str | os.PathLike

EPISODE_KEYS = (
    "episode_id",
    "trajectory_id",
    "scene_id",
    "start_position",
    "start_rotation",
    "info",
    "goals",
    "instruction",
    "reference_path",
)
REQUIRED_EPISODE_KEYS = ("episode_id", "trajectory_id", "scene_id", "start_position")
REQUIRED_EPISODE_KEYS += ("start_rotation", "instruction")
INSTRUCTION_KEYS = ("instruction_text", "instruction_tokens")
GOAL_KEYS = ("position", "radius")
GROUND_TRUTH_KEYS = ("locations", "actions", "forward_steps")
TOP_LEVEL_KEYS = ("episodes", "instruction_vocab")
QUATERNION_NORM_TOLERANCE = 1e-3
NUM_ACTIONS = 4
STOP, MOVE_FORWARD = 0, 1
_GZIP_MAGIC = b"\x1f\x8b"


# ----------------------------------------------------------------------------- raw JSON


def read_json(path: PathLike) -> Any:
    """Decode a gzip-compressed or plain JSON file.

    Raises EpisodeFormatError (record None) when the file cannot be read, is not valid gzip, is
    not UTF-8 or not JSON (``NaN`` and ``Infinity`` are not JSON and are refused too).
    """
    name = str(path)
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise EpisodeFormatError(
            name, None, None, f"cannot read the file ({exc.strerror})"
        ) from None
    raw = _gunzip(raw, name)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise EpisodeFormatError(name, None, None, f"not UTF-8 text ({exc.reason})") from None
    try:
        return json.loads(text, parse_constant=_refuse_constant)
    except (json.JSONDecodeError, ValueError) as exc:
        raise EpisodeFormatError(name, None, None, f"not valid JSON ({exc})") from None


def _gunzip(raw: bytes, name: str) -> bytes:
    """Decompress ``raw`` if it is gzip; refuse a ``.gz`` file that is not."""
    if not raw.startswith(_GZIP_MAGIC):
        if name.endswith(".gz"):
            raise EpisodeFormatError(name, None, None, "not gzip-compressed (bad magic bytes)")
        return raw
    try:
        return gzip.decompress(raw)
    except (OSError, EOFError, zlib.error) as exc:
        raise EpisodeFormatError(name, None, None, f"corrupt gzip data ({exc})") from None


def _refuse_constant(name: str) -> Any:
    """``json.loads`` hook refusing NaN and infinities."""
    raise ValueError(f"{name} is not allowed")


def write_json(data: Any, path: PathLike) -> None:
    """Write ``data`` as compact JSON, gzip-compressed when ``path`` ends in ``.gz``; atomically.

    The gzip header carries no time stamp or name, so equal data gives equal bytes.
    """
    payload = json.dumps(data, allow_nan=False, separators=(",", ":")).encode("utf-8")
    if str(path).endswith(".gz"):
        payload = gzip.compress(payload, compresslevel=6, mtime=0)
    atomic_write_bytes(path, payload)


# ----------------------------------------------------------------------------- value checks


class _Where:
    """Where a value sits: file, episode record and field, to build EpisodeFormatError."""

    def __init__(self, path: str, record: str | None) -> None:
        self.path = path
        self.record = record

    def error(self, field: str | None, problem: str) -> EpisodeFormatError:
        """The error for ``field`` with ``problem``."""
        return EpisodeFormatError(self.path, self.record, field, problem)


def _is_number(value: Any) -> bool:
    """A finite int or float (one that a float can hold), not a bool."""
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


def _is_int(value: Any) -> bool:
    """An int, not a bool."""
    return isinstance(value, int) and not isinstance(value, bool)


def _numbers(value: Any, n: int, where: _Where, field: str) -> tuple[float, ...]:
    """``value`` as a tuple of ``n`` floats, or an error naming ``field``."""
    if not isinstance(value, list) or len(value) != n or not all(_is_number(v) for v in value):
        raise where.error(field, f"must be a list of {n} finite numbers, got {_show(value)}")
    return tuple(float(v) for v in value)


def _points(value: Any, where: _Where, field: str) -> tuple[tuple[float, ...], ...]:
    """A non-empty list of [x, y, z] points."""
    if not isinstance(value, list) or not value:
        raise where.error(
            field, f"must be a non-empty list of [x, y, z] points, got {_show(value)}"
        )
    return tuple(_numbers(p, 3, where, f"{field}[{i}]") for i, p in enumerate(value))


def _object(value: Any, where: _Where, field: str | None) -> Mapping[str, Any]:
    """``value`` if it is a JSON object."""
    if not isinstance(value, dict):
        raise where.error(field, f"must be an object, got {_show(value)}")
    return value


def _only_keys(d: Mapping[str, Any], allowed: Sequence[str], where: _Where, field: str) -> None:
    """Refuse keys the schema has no place to keep (they would be lost on writing)."""
    for key in d:
        if key not in allowed:
            raise where.error(
                f"{field}.{key}", f"unknown key (allowed: {', '.join(allowed)}); it cannot be kept"
            )


def _show(value: Any) -> str:
    """A short rendering of a bad value for an error message."""
    text = json.dumps(value) if _jsonable(value) else repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _jsonable(value: Any) -> bool:
    """Whether json.dumps can render ``value``."""
    try:
        json.dumps(value, allow_nan=False)
    except (TypeError, ValueError):
        return False
    return True


# ----------------------------------------------------------------------------- episodes


def episode_record(d: Any, index: int) -> str:
    """The record name used in errors: the episode id if it is valid, else ``at index N``."""
    if isinstance(d, dict) and _valid_id(d.get("episode_id")):
        return str(d["episode_id"])
    return f"at index {index}"


def _valid_id(value: Any) -> bool:
    """An episode id is an int or a non-empty string."""
    return _is_int(value) or (isinstance(value, str) and value != "")


def episode_from_dict(d: Any, path: PathLike, index: int, num_vocab: int | None = None) -> Episode:
    """Validate one episode dict and build its Episode.

    ``index`` is the episode's position in the file (named in errors when its id is bad);
    ``num_vocab``, when given, bounds the instruction token ids. Raises EpisodeFormatError.
    """
    where = _Where(str(path), episode_record(d, index))
    d = _object(d, where, None)
    for key in REQUIRED_EPISODE_KEYS:
        if key not in d:
            raise where.error(key, "is missing")
    if not _valid_id(d["episode_id"]):
        raise where.error(
            "episode_id", f"must be an int or a non-empty string, got {_show(d['episode_id'])}"
        )
    return Episode(
        episode_id=d["episode_id"],
        trajectory_id=_trajectory_id(d["trajectory_id"], where),
        scene_id=_scene_id(d["scene_id"], where),
        start_position=_numbers(d["start_position"], 3, where, "start_position"),  # type: ignore[arg-type]
        start_rotation=_rotation(d["start_rotation"], where),
        instruction=_instruction(d["instruction"], where, num_vocab),
        goals=_goals(d["goals"], where) if "goals" in d else None,
        reference_path=_points(d["reference_path"], where, "reference_path")  # type: ignore[arg-type]
        if "reference_path" in d
        else None,
        info=_info(d["info"], where) if "info" in d else None,
        extra={k: v for k, v in d.items() if k not in EPISODE_KEYS},
    )


def _trajectory_id(value: Any, where: _Where) -> int:
    """``trajectory_id`` is an int."""
    if not _is_int(value):
        raise where.error("trajectory_id", f"must be an int, got {_show(value)}")
    return value


def _scene_id(value: Any, where: _Where) -> str:
    """``scene_id`` is a non-empty string."""
    if not isinstance(value, str) or not value:
        raise where.error("scene_id", f"must be a non-empty string, got {_show(value)}")
    return value


def _rotation(value: Any, where: _Where) -> tuple[float, float, float, float]:
    """``start_rotation`` is a unit quaternion [x, y, z, w]."""
    quat = _numbers(value, 4, where, "start_rotation")
    norm = math.sqrt(sum(q * q for q in quat))
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise where.error(
            "start_rotation", f"must be a unit quaternion [x, y, z, w], norm is {norm:.6g}"
        )
    return quat  # type: ignore[return-value]


def _instruction(value: Any, where: _Where, num_vocab: int | None) -> Instruction:
    """``instruction`` holds ``instruction_text`` (str) and ``instruction_tokens`` (ints)."""
    d = _object(value, where, "instruction")
    _only_keys(d, INSTRUCTION_KEYS, where, "instruction")
    for key in INSTRUCTION_KEYS:
        if key not in d:
            raise where.error(f"instruction.{key}", "is missing")
    if not isinstance(d["instruction_text"], str):
        raise where.error(
            "instruction.instruction_text", f"must be a string, got {_show(d['instruction_text'])}"
        )
    return Instruction(d["instruction_text"], _tokens(d["instruction_tokens"], where, num_vocab))


def _tokens(value: Any, where: _Where, num_vocab: int | None) -> tuple[int, ...]:
    """Token ids: a list of non-negative ints, below ``num_vocab`` when it is known."""
    field = "instruction.instruction_tokens"
    if not isinstance(value, list) or not all(_is_int(t) for t in value):
        raise where.error(field, f"must be a list of ints, got {_show(value)}")
    bad = next((t for t in value if t < 0 or (num_vocab is not None and t >= num_vocab)), None)
    if bad is not None:
        bound = "non-negative" if num_vocab is None else f"in 0..{num_vocab - 1} (the vocabulary)"
        raise where.error(field, f"token ids must be {bound}, got {bad}")
    return tuple(value)


def _goals(value: Any, where: _Where) -> tuple[Goal, ...]:
    """``goals`` is a non-empty list of {position, radius}."""
    if not isinstance(value, list) or not value:
        raise where.error("goals", f"must be a non-empty list of goals, got {_show(value)}")
    return tuple(_goal(g, where, f"goals[{i}]") for i, g in enumerate(value))


def _goal(value: Any, where: _Where, field: str) -> Goal:
    """One goal: a position and an optional positive radius (3.0 m when absent)."""
    d = _object(value, where, field)
    _only_keys(d, GOAL_KEYS, where, field)
    if "position" not in d:
        raise where.error(f"{field}.position", "is missing")
    position = _numbers(d["position"], 3, where, f"{field}.position")
    radius = d.get("radius", Goal.radius)
    if not _is_number(radius) or radius <= 0:
        raise where.error(f"{field}.radius", f"must be a positive number, got {_show(radius)}")
    return Goal(position=position, radius=float(radius))  # type: ignore[arg-type]


def _info(value: Any, where: _Where) -> dict:
    """``info`` is an object; its ``geodesic_distance``, if any, a non-negative number."""
    d = _object(value, where, "info")
    if "geodesic_distance" in d:
        dist = d["geodesic_distance"]
        if not _is_number(dist) or dist < 0:
            raise where.error(
                "info.geodesic_distance", f"must be a non-negative number, got {_show(dist)}"
            )
    return dict(d)


def episode_to_dict(ep: Episode) -> dict[str, Any]:
    """The R2R-CE dict of an episode, keys in R2R-CE's order, absent optional fields left out,
    ``extra`` keys last."""
    clash = sorted(set(ep.extra) & set(EPISODE_KEYS))
    if clash:
        raise ValueError(f"episode {ep.episode_id}: Episode.extra repeats schema fields {clash}")
    d: dict[str, Any] = {
        "episode_id": ep.episode_id,
        "trajectory_id": ep.trajectory_id,
        "scene_id": ep.scene_id,
        "start_position": [float(v) for v in ep.start_position],
        "start_rotation": [float(v) for v in ep.start_rotation],
    }
    if ep.info is not None:
        d["info"] = dict(ep.info)
    if ep.goals is not None:
        d["goals"] = [_goal_to_dict(g) for g in ep.goals]
    d["instruction"] = {
        "instruction_text": ep.instruction.instruction_text,
        "instruction_tokens": [int(t) for t in ep.instruction.instruction_tokens],
    }
    if ep.reference_path is not None:
        d["reference_path"] = [[float(v) for v in p] for p in ep.reference_path]
    d.update(ep.extra)
    return d


def _goal_to_dict(goal: Goal) -> dict[str, Any]:
    """A goal as R2R-CE writes it."""
    return {"position": [float(v) for v in goal.position], "radius": float(goal.radius)}


def parse_episode_list(
    raw: Any, path: PathLike, num_vocab: int | None = None, max_errors: int | None = 1
) -> tuple[list[Episode], list[EpisodeFormatError]]:
    """Validate every episode of an ``episodes`` list independently.

    Returns the valid episodes and the errors (duplicate ids included). With ``max_errors`` it
    stops at that many errors; with None it validates every episode and returns all errors.
    """
    where = _Where(str(path), None)
    if not isinstance(raw, list):
        return [], [where.error("episodes", f"must be a list, got {_show(raw)}")]
    episodes: list[Episode] = []
    errors: list[EpisodeFormatError] = []
    seen: dict[str, int] = {}
    for index, item in enumerate(raw):
        if max_errors is not None and len(errors) >= max_errors:
            break
        try:
            episode = episode_from_dict(item, path, index, num_vocab)
        except EpisodeFormatError as exc:
            errors.append(exc)
            continue
        key = str(episode.episode_id)
        if key in seen:
            problem = f"repeats the id of the episode at index {seen[key]}"
            errors.append(_Where(str(path), key).error("episode_id", problem))
            continue
        seen[key] = index
        episodes.append(episode)
    return episodes, errors


def split_episode_file(data: Any, path: PathLike) -> tuple[Any, Any | None]:
    """Check the top level of an episodes file; return its raw episode list and raw vocabulary
    (None when the file has none)."""
    where = _Where(str(path), None)
    if not isinstance(data, dict) or "episodes" not in data:
        raise where.error(None, "top level must be an object with an 'episodes' list")
    for key in data:
        if key not in TOP_LEVEL_KEYS:
            raise where.error(key, f"unknown top-level key (allowed: {', '.join(TOP_LEVEL_KEYS)})")
    return data["episodes"], data.get("instruction_vocab")


def episode_set_from_json(data: Any, path: PathLike) -> EpisodeSet:
    """Validate a decoded episodes file and build its EpisodeSet (first error raised)."""
    raw_episodes, raw_vocab = split_episode_file(data, path)
    vocab = None if raw_vocab is None else vocabulary_from_dict(raw_vocab, str(path))
    num_vocab = None if vocab is None else vocab.num_vocab
    episodes, errors = parse_episode_list(raw_episodes, path, num_vocab, max_errors=1)
    if errors:
        raise errors[0]
    return EpisodeSet(episodes=tuple(episodes), vocab=vocab)


def episode_set_to_json(episode_set: EpisodeSet) -> dict[str, Any]:
    """The R2R-CE top-level dict of an EpisodeSet (no ``instruction_vocab`` when vocab is None)."""
    data: dict[str, Any] = {"episodes": [episode_to_dict(ep) for ep in episode_set.episodes]}
    if episode_set.vocab is not None:
        data["instruction_vocab"] = vocabulary_to_dict(episode_set.vocab)
    return data


def read_episodes(path: PathLike) -> EpisodeSet:
    """Read and validate an R2R-CE episodes file (``.json.gz`` or ``.json``)."""
    return episode_set_from_json(read_json(path), path)


def write_episodes(episode_set: EpisodeSet, path: PathLike) -> None:
    """Validate and atomically write an EpisodeSet as an R2R-CE episodes file.

    Raises EpisodeFormatError (naming ``path``) if the episodes break the schema, and
    OutputFolderError if the folder cannot be created or written.
    """
    data = _json_roundtrip(_to_json(episode_set_to_json, episode_set, path), path)
    episode_set_from_json(data, path)
    write_json(data, path)


def _to_json(convert: Any, value: Any, path: PathLike) -> Any:
    """Run a to-JSON converter, turning its ValueError into EpisodeFormatError on ``path``."""
    try:
        return convert(value)
    except (TypeError, ValueError) as exc:
        raise EpisodeFormatError(str(path), None, None, str(exc)) from None


def _json_roundtrip(data: Any, path: PathLike) -> Any:
    """``data`` as JSON would give it back (tuples to lists), refusing what JSON cannot hold."""
    try:
        return json.loads(json.dumps(data, allow_nan=False))
    except (TypeError, ValueError) as exc:
        raise EpisodeFormatError(
            str(path), None, None, f"cannot be written as JSON ({exc})"
        ) from None


# ----------------------------------------------------------------------------- ground truth


def ground_truth_from_dict(d: Any, path: PathLike, record: str) -> GroundTruth:
    """Validate one ground-truth entry (``record`` is its episode id key) and build it.

    Rules: ``actions`` are ints in 0..3 ending with 0 (STOP); ``forward_steps`` equals the number
    of 1s (MOVE_FORWARD) in actions; ``len(locations) == forward_steps + 1``.
    """
    where = _Where(str(path), record)
    d = _object(d, where, None)
    for key in GROUND_TRUTH_KEYS:
        if key not in d:
            raise where.error(key, "is missing")
    _only_keys(d, GROUND_TRUTH_KEYS, where, "ground truth")
    actions = _actions(d["actions"], where)
    steps = d["forward_steps"]
    if not _is_int(steps) or steps != actions.count(MOVE_FORWARD):
        problem = (
            f"must equal the number of MOVE_FORWARD (1) actions, {actions.count(MOVE_FORWARD)}"
        )
        raise where.error("forward_steps", f"{problem}, got {_show(steps)}")
    locations = _points(d["locations"], where, "locations")
    if len(locations) != steps + 1:
        problem = f"must hold forward_steps + 1 = {steps + 1} points, got {len(locations)}"
        raise where.error("locations", problem)
    return GroundTruth(locations=locations, actions=actions, forward_steps=steps)  # type: ignore[arg-type]


def _actions(value: Any, where: _Where) -> tuple[int, ...]:
    """Low-level action ids 0..3, non-empty, ending with STOP (0)."""
    if not isinstance(value, list) or not value or not all(_is_int(a) for a in value):
        raise where.error("actions", f"must be a non-empty list of ints, got {_show(value)}")
    bad = next((a for a in value if not 0 <= a < NUM_ACTIONS), None)
    if bad is not None:
        raise where.error("actions", f"action ids must be in 0..{NUM_ACTIONS - 1}, got {bad}")
    if value[-1] != STOP:
        raise where.error("actions", f"must end with STOP (0), ends with {value[-1]}")
    return tuple(value)


def ground_truth_to_dict(gt: GroundTruth) -> dict[str, Any]:
    """One ground-truth entry as R2R-CE writes it."""
    return {
        "locations": [[float(v) for v in p] for p in gt.locations],
        "forward_steps": int(gt.forward_steps),
        "actions": [int(a) for a in gt.actions],
    }


def parse_ground_truth_map(
    data: Any, path: PathLike, max_errors: int | None = 1
) -> tuple[dict[str, GroundTruth], list[EpisodeFormatError]]:
    """Validate every entry of a decoded ground-truth file independently.

    Returns the valid entries and the errors: at most ``max_errors`` (it stops there), or all of
    them with None.
    """
    if not isinstance(data, dict):
        return {}, [
            _Where(str(path), None).error(None, "top level must be an object of episode ids")
        ]
    result: dict[str, GroundTruth] = {}
    errors: list[EpisodeFormatError] = []
    for key, entry in data.items():
        if max_errors is not None and len(errors) >= max_errors:
            break
        try:
            result[key] = ground_truth_from_dict(entry, path, key)
        except EpisodeFormatError as exc:
            errors.append(exc)
    return result, errors


def read_ground_truth(path: PathLike) -> dict[str, GroundTruth]:
    """Read and validate an R2R-CE ground-truth file, keyed by the episode id string."""
    result, errors = parse_ground_truth_map(read_json(path), path)
    if errors:
        raise errors[0]
    return result


def write_ground_truth(mapping: Mapping[str | int, GroundTruth], path: PathLike) -> None:
    """Validate and atomically write a ground-truth file; keys are written as ``str(key)``.

    Raises EpisodeFormatError on a bad entry or two keys with the same string, OutputFolderError
    if the folder cannot be created or written.
    """
    data: dict[str, Any] = {}
    for key, gt in mapping.items():
        name = str(key)
        if name in data:
            raise EpisodeFormatError(str(path), name, None, "two entries have this episode id")
        data[name] = ground_truth_to_dict(gt)
    data = _json_roundtrip(data, path)
    _, errors = parse_ground_truth_map(data, path)
    if errors:
        raise errors[0]
    write_json(data, path)
