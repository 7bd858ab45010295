"""The results folder on disk: the episodes JSONL, resume bookkeeping, config and summaries.

``episodes.jsonl`` holds one JSON object per finished episode, appended and flushed as it
finishes; the parent process is its only writer. On resume the lines already there are kept
and a last line without its newline (a process killed mid-write) is cut off. ``config.json``
holds the resolved ``EvalConfig``; ``summary.json`` and ``summary.md`` the aggregate metrics.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..agent_config import fields_read_by
from ..errors import OutputFolderError
from .errors import EvaluationError
from .tables import results_table_markdown

if TYPE_CHECKING:
    from .runner import EvalConfig

EPISODES_FILE = "episodes.jsonl"
SUMMARY_JSON = "summary.json"
SUMMARY_MD = "summary.md"
CONFIG_JSON = "config.json"


def _cut_truncated_tail(path: Path) -> None:
    """Cut a last line that lacks its newline (a write interrupted by a kill) off ``path``."""
    with open(path, "rb+") as handle:
        data = handle.read()
        if not data or data.endswith(b"\n"):
            return
        handle.truncate(data.rfind(b"\n") + 1)


def _read_records(path: Path) -> list[dict[str, Any]]:
    """The complete records of a JSONL file (a last line without newline is not complete)."""
    if not path.exists():
        return []
    text = path.read_bytes().decode("utf-8")
    complete = text[: text.rfind("\n") + 1] if "\n" in text else ""
    records = []
    for number, line in enumerate(complete.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError as error:
            raise EvaluationError(f"{path}, line {number}: not valid JSON ({error})") from None
    return records


def load_results(output_dir: str | Path) -> list[dict[str, Any]]:
    """The episode records of a results folder, in file order (an unfinished last line is
    skipped)."""
    return _read_records(Path(output_dir) / EPISODES_FILE)


def _prepare_results_file(path: Path, resume: bool) -> list[dict[str, Any]]:
    """Make ``path`` ready to append to; return the records kept from an earlier run."""
    if not resume or not path.exists():
        path.write_text("")
        return []
    _cut_truncated_tail(path)
    return _read_records(path)


class _JsonlWriter:
    """Appends one record per line to a file, flushing after each."""

    def __init__(self, path: Path):
        self._handle = open(path, "a", encoding="utf-8")

    def write(self, record: Mapping[str, Any]) -> None:
        self._handle.write(json.dumps(record) + "\n")
        self._handle.flush()

    def close(self) -> None:
        self._handle.close()


# --- config and summary files -------------------------------------------------------------


def _write_json(path: Path, value: Any) -> None:
    """Write ``value`` as indented JSON; values JSON cannot hold are written as their repr."""
    path.write_text(_to_json(value, indent=2) + "\n", encoding="utf-8")


def _to_json(value: Any, indent: int | None = None) -> str:
    return json.dumps(value, indent=indent, default=repr)


def _write_summary(output_dir: Path, config: EvalConfig, metrics: dict[str, float]) -> None:
    """``summary.json`` and ``summary.md``."""
    summary = {
        "split": config.split,
        "agent": config.agent,
        "count": metrics["count"],
        "metrics": metrics,
        "config": asdict(config),
    }
    _write_json(output_dir / SUMMARY_JSON, summary)
    title = f"# {config.agent} on {config.split} ({metrics['count']} episodes)\n\n"
    table = results_table_markdown({config.agent: metrics})
    (output_dir / SUMMARY_MD).write_text(title + table, encoding="utf-8")


def _agent_defaults() -> dict[str, Any]:
    """The ``AgentConfig`` defaults as plain JSON (what a field added later stood for)."""
    from ..agent_config import AgentConfig

    return json.loads(_to_json(asdict(AgentConfig())))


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


def same_settings(previous: Any, current: Any, defaults: Any) -> bool:
    """Whether recorded settings ``previous`` are ``current`` (``settings_difference``)."""
    return settings_difference(previous, current, defaults, "settings") is None


def check_same_run(
    output_dir: Path, *, split: str, agent: str, agent_kwargs: Mapping[str, Any]
) -> None:
    """Refuse a folder written for another split, agent or agent arguments (checkpoint digests
    included; see ``settings_difference`` for fields added since), naming the first field that
    differs. Of the agent's setting only the fields the agent reads count
    (``agent_config.fields_read_by``). A folder without ``config.json`` passes."""
    path = Path(output_dir) / CONFIG_JSON
    if not path.exists():
        return
    previous = json.loads(path.read_text(encoding="utf-8"))
    read = fields_read_by(agent)
    defaults = {"agent": _read_only(_agent_defaults(), read)}
    current = {"split": split, "agent": agent, "agent_kwargs": dict(agent_kwargs)}
    for key, value in current.items():
        if key not in previous:
            continue
        before, now = previous[key], json.loads(_to_json(value))
        if key == "agent_kwargs":
            before, now = _with_read_fields(before, read), _with_read_fields(now, read)
        found = settings_difference(before, now, defaults, key)
        if found is not None:
            raise EvaluationError(
                f"{output_dir} holds results for another run ({found}): use another output "
                "folder or delete that one"
            )


def _read_only(setting: Any, read: frozenset[str]) -> Any:
    return {k: v for k, v in setting.items() if k in read} if isinstance(setting, dict) else setting


def _with_read_fields(agent_kwargs: Any, read: frozenset[str]) -> Any:
    """``agent_kwargs`` with its ``agent`` setting cut to the fields in ``read``."""
    if not isinstance(agent_kwargs, dict) or "agent" not in agent_kwargs:
        return agent_kwargs
    return {**agent_kwargs, "agent": _read_only(agent_kwargs["agent"], read)}


def _make_output_dir(output_dir: Path) -> None:
    try:
        output_dir.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputFolderError(f"cannot create {output_dir}: {error}") from None


__all__ = ["CONFIG_JSON", "EPISODES_FILE", "SUMMARY_JSON", "SUMMARY_MD", "load_results"]
