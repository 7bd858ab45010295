"""The results folder on disk: the episodes JSONL, resume bookkeeping, config and summaries.

``episodes.jsonl`` holds one JSON object per finished episode, appended and flushed as it
finishes; the parent process is its only writer. On resume the lines already there are kept
and a last line without its newline (a process killed mid-write) is cut off. ``config.json``
holds the resolved ``EvalConfig``, the run's identity (``run_identity``) and its ``run_id``,
which every record carries: ``load_results`` refuses a folder with a record of another run.
``summary.json`` and ``summary.md`` hold the aggregate metrics and the digest of the
episodes' actions (``actions_digest``), so a rerun shows at once whether any decision moved.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Mapping
from dataclasses import asdict
from pathlib import Path
from typing import Any

from ..errors import OutputFolderError
from .errors import EvaluationError
from .run_config import EvalConfig
from .run_identity import RunIdentity, identity_difference, plain_json
from .tables import results_table_markdown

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
    skipped). Where the folder has a ``config.json``, every record must carry its ``run_id``:
    an ``EvaluationError`` names the first line that does not (records of another run mixed
    in, or a folder written before runs had identities)."""
    folder = Path(output_dir)
    records = _read_records(folder / EPISODES_FILE)
    config_path = folder / CONFIG_JSON
    if config_path.is_file():
        _check_records_belong(folder, _read_config(config_path).get("run_id"), records)
    return records


def _read_config(path: Path) -> dict[str, Any]:
    try:
        recorded = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        raise EvaluationError(f"{path}: not valid JSON ({error})") from None
    if not isinstance(recorded, dict):
        raise EvaluationError(f"{path}: expected a JSON object")
    return recorded


def _check_records_belong(
    folder: Path, run_id: str | None, records: Iterable[Mapping[str, Any]]
) -> None:
    """Raise unless every record carries ``run_id`` (the folder's ``config.json``'s)."""
    if run_id is None:
        raise EvaluationError(
            f"{folder / CONFIG_JSON}: field 'run_id' is missing (the folder predates run "
            "identities, so its records cannot be told from another run's): rerun into a new "
            "folder"
        )
    for number, record in enumerate(records, start=1):
        if record.get("run_id") != run_id:
            raise EvaluationError(
                f"{folder / EPISODES_FILE}, line {number} (episode "
                f"{record.get('episode_id')!r}): field 'run_id' is {record.get('run_id')!r}, "
                f"but {CONFIG_JSON} is run {run_id!r}: the folder mixes runs; rerun into a new "
                "folder"
            )


def _prepare_results_file(path: Path, resume: bool, run_id: str) -> list[dict[str, Any]]:
    """Make ``path`` ready to append to; return the records kept from an earlier run, each of
    which must carry ``run_id``."""
    if not resume or not path.exists():
        path.write_text("")
        return []
    _cut_truncated_tail(path)
    records = _read_records(path)
    _check_records_belong(path.parent, run_id, records)
    return records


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


def actions_digest(records: Iterable[Mapping[str, Any]]) -> str:
    """The golden-action digest of episode records: SHA-256 (16 hex digits) of every
    episode's id and low-level actions, in episode-id order. Two runs of the same episodes
    have the same digest exactly when every episode took the same actions."""
    pairs = sorted((str(r["episode_id"]), [int(a) for a in r["actions"]]) for r in records)
    text = json.dumps(pairs, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def recorded_config(config: EvalConfig, run_id: str) -> dict[str, Any]:
    """What ``config.json`` holds: the split, agent, run id, identity, source and config."""
    return {
        "split": config.split,
        "agent": config.agent,
        "run_id": run_id,
        "identity": config.identity.as_dict(),
        "source": dict(config.source),
        "config": dict(config.config),
    }


def _write_summary(
    output_dir: Path, config: EvalConfig, metrics: dict[str, float], digest: str
) -> None:
    """``summary.json`` and ``summary.md``."""
    summary = {
        "split": config.split,
        "agent": config.agent,
        "count": metrics["count"],
        "metrics": metrics,
        "actions_digest": digest,
        "identity": config.identity.as_dict(),
    }
    _write_json(output_dir / SUMMARY_JSON, summary)
    title = f"# {config.agent} on {config.split} ({metrics['count']} episodes)\n\n"
    table = results_table_markdown({config.agent: metrics})
    note = f"\nActions digest `{digest}` (`dreamwalker verify {output_dir}` recomputes it).\n"
    (output_dir / SUMMARY_MD).write_text(title + table + note, encoding="utf-8")


def _setting_defaults(agent: str) -> dict[str, Any]:
    """The defaults of the ``AgentConfig`` fields ``agent`` reads, as plain JSON (what a field
    added since a folder was written stood for)."""
    from ..agent_config import AgentConfig
    from .agent_registry import AGENTS

    defaults = plain_json(asdict(AgentConfig()))
    spec = AGENTS.get(agent)
    read = spec.fields_read if spec is not None else frozenset(defaults)
    return {k: v for k, v in defaults.items() if k in read}


def resumed_run_id(output_dir: Path, identity: RunIdentity) -> str | None:
    """The ``run_id`` of the run in ``output_dir`` when it is this ``identity``'s (None for a
    folder without ``config.json``); an ``EvaluationError`` naming the first field that
    differs when it holds another run's results."""
    path = Path(output_dir) / CONFIG_JSON
    if not path.exists():
        return None
    previous = _read_config(path)
    if "identity" not in previous or "run_id" not in previous:
        raise EvaluationError(
            f"{path}: field 'identity' is missing (the folder predates run identities): use "
            "another output folder or delete that one"
        )
    current = identity.as_dict()
    found = identity_difference(previous["identity"], current, _setting_defaults(identity.agent))
    if found is not None:
        raise EvaluationError(
            f"{output_dir} holds results for another run ({found}): use another output "
            "folder or delete that one"
        )
    return str(previous["run_id"])


def _make_output_dir(output_dir: Path) -> None:
    try:
        output_dir.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputFolderError(f"cannot create {output_dir}: {error}") from None


__all__ = ["CONFIG_JSON", "EPISODES_FILE", "SUMMARY_JSON", "SUMMARY_MD", "load_results"]
