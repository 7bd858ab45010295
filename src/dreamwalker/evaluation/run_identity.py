"""What makes a results folder the run it is, so that resuming never mixes two runs.

A ``RunIdentity`` holds everything that decides a folder's records: the split, the agent and
the part of its setting it reads (``agent_registry``), the digest of every checkpoint it
loads, the digests of the episodes and ground-truth files actually read, the benchmark's
digest, the world and task settings, the instruction swap and the episode selection. The
runner records it in ``config.json`` and, on resume, refuses a folder whose identity differs,
naming the first field, before any episode runs. Its short digest is the folder's ``run_id``,
which every record carries, so a reader (``results_file.load_results``) can tell records that
do not belong to the folder's config.

A field added to the code after a folder was written counts as the same only at its default
value (new fields default to the behaviour from before they existed; ``settings_difference``).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from typing import Any

RUN_ID_LENGTH = 16
"""Hex digits of a run id."""


def plain_json(value: Any) -> Any:
    """``value`` as plain JSON data (tuples as lists, what JSON cannot hold as its repr)."""
    return json.loads(json.dumps(value, default=repr))


def canonical_digest(value: Any) -> str:
    """SHA-256 (hex) of ``value``'s canonical JSON (sorted keys, no spaces)."""
    text = json.dumps(plain_json(value), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class EpisodeSelection:
    """Which episodes of the split a run evaluates: all of them (``count`` None; ``spread``
    is then False), the first ``count``, or (``spread``) ``count`` spread evenly over the
    split."""

    count: int | None = None
    spread: bool = False

    def __post_init__(self) -> None:
        if self.count is not None and self.count < 1:
            raise ValueError(f"--max-episodes must be at least 1, got {self.count}")
        if self.count is None:
            object.__setattr__(self, "spread", False)  # all episodes, however taken


@dataclass(frozen=True)
class RunIdentity:
    """Everything that decides a results folder's records (see the module doc).

    split, agent: names. setting: the ``AgentConfig`` fields the agent reads, as JSON.
    checkpoints: ``{kind: SHA-256 of the weights file (16 hex digits)}``. benchmark: the
    benchmark digest ``benchmark.json`` records (None for a folder without one). episodes_file,
    ground_truth_file: SHA-256 of the decompressed files read (None where there is none).
    world: the world and task settings (houses, navigation, rendering, action limits) as
    JSON. swap_instructions: the language check. selection: the episode selection.
    """

    split: str
    agent: str
    setting: dict[str, Any] = field(default_factory=dict)
    checkpoints: dict[str, str] = field(default_factory=dict)
    benchmark: str | None = None
    episodes_file: str | None = None
    ground_truth_file: str | None = None
    world: dict[str, Any] = field(default_factory=dict)
    swap_instructions: bool = False
    selection: EpisodeSelection = field(default_factory=EpisodeSelection)

    def as_dict(self) -> dict[str, Any]:
        """The identity as plain JSON data (what ``config.json`` records)."""
        return plain_json(asdict(self))

    @property
    def run_id(self) -> str:
        """The identity's short digest: a new folder's ``run_id``."""
        return canonical_digest(self.as_dict())[:RUN_ID_LENGTH]


def settings_difference(previous: Any, current: Any, defaults: Any, path: str) -> str | None:
    """The first field (dotted ``path``) where recorded settings ``previous`` are not
    ``current``, with both values; ``None`` when they are the same. A key that ``current`` has
    and ``previous`` lacks (a field added to the code after the run was written) counts as the
    same only when its current value is its default in ``defaults`` (new fields default to the
    behaviour from before they existed). Keys only in ``previous`` are differences."""
    if isinstance(previous, dict) and isinstance(current, dict):
        defaults = defaults if isinstance(defaults, dict) else {}
        for key in sorted(set(previous) - set(current)):
            return f"{path}.{key} is {previous[key]!r} there and gone here"
        for key, value in current.items():
            if key in previous:
                found = settings_difference(
                    previous[key], value, defaults.get(key), f"{path}.{key}"
                )
                if found is not None:
                    return found
            elif key not in defaults or value != defaults[key]:
                return f"{path}.{key} is missing there, {value!r} here"
        return None
    return None if previous == current else f"{path} is {previous!r} there, {current!r} here"


def identity_difference(
    previous: dict[str, Any], current: dict[str, Any], setting_defaults: dict[str, Any]
) -> str | None:
    """The first field where a recorded identity ``previous`` differs from ``current`` (both
    ``RunIdentity.as_dict()``), or None. ``setting_defaults`` are the defaults of the agent's
    setting, for fields added to ``AgentConfig`` since ``previous`` was written."""
    return settings_difference(previous, current, {"setting": setting_defaults}, "identity")


__all__ = [
    "EpisodeSelection",
    "plain_json",
    "RunIdentity",
    "canonical_digest",
    "identity_difference",
    "settings_difference",
]
