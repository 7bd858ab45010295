"""Errors a user can act on: each names the file, the record and the field when there is one."""

from __future__ import annotations


class DreamwalkerError(Exception):
    """Base class for errors shown to users as one line, never as a deep traceback."""


class EpisodeFormatError(DreamwalkerError):
    """An episode or ground-truth file does not follow the R2R-CE schema.

    The message names the file, the episode id (or index) and the field.
    """

    def __init__(self, path: str, record: str | None, field: str | None, problem: str):
        self.path = path
        self.record = record
        self.field = field
        self.problem = problem
        where = str(path)
        if record is not None:
            where += f", episode {record}"
        if field is not None:
            where += f", field '{field}'"
        super().__init__(f"{where}: {problem}")


class UnknownSceneError(DreamwalkerError):
    """A scene id names neither a procedural house (`house/NNNNN`) nor a readable mesh file."""


class SceneFormatError(DreamwalkerError):
    """A mesh file (.glb/.gltf) is corrupt or holds no triangles."""


class SceneFloorError(DreamwalkerError):
    """A scene has no floor the agent can use: none found, or too small for the agent.

    The message names the scene (its file) and says what the agent needs.
    """


class WrongUpAxisError(SceneFloorError):
    """A scene file has no usable floor with the chosen up axis, but has one with the other."""


class OffNavigableError(DreamwalkerError):
    """A position (start, goal, waypoint) lies off the navigable area of its scene."""


class CheckpointError(DreamwalkerError):
    """A checkpoint file or its card is missing, corrupt or does not match the model."""


class UnverifiedCheckpointWarning(UserWarning):
    """A checkpoint's card records no digest of its weights (a card written before cards had
    one), so the weights are loaded without being checked against it."""


class OutputFolderError(DreamwalkerError):
    """An output folder cannot be created or written."""


class UnknownEpisodeError(DreamwalkerError, KeyError):
    """An episode id that the split does not have (a ``KeyError`` too, for lookups)."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""
