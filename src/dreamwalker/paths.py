"""Output folders and files: create them, write them atomically, or fail with one clear line."""

from __future__ import annotations

import os
import tempfile
import uuid
from pathlib import Path

from .errors import OutputFolderError


def _reason(error: OSError) -> str:
    return error.strerror or type(error).__name__


def ensure_output_dir(path: str | Path) -> Path:
    """Create ``path`` (and parents) and check it is writable; raise ``OutputFolderError``."""
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".write-test-"):
            pass
    except OSError as error:
        raise OutputFolderError(
            f"cannot write to output folder {folder}: {_reason(error)}"
        ) from None
    return folder


def ensure_output_dirs(*paths: str | Path | None) -> None:
    """``ensure_output_dir`` of each path that is not None: a command checks every folder it
    will write to before it starts its work, so a bad one fails in one line at once."""
    for path in paths:
        if path is not None:
            ensure_output_dir(path)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder, fsync and a
    rename, so readers never see a half-written file and an old file survives a failed write.

    Raises ``OutputFolderError`` (one line, naming the folder or file) on any OS failure.
    """
    target = Path(path)
    folder = target.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputFolderError(f"cannot create folder {folder}: {_reason(error)}") from None
    temp = folder / f".{target.name}.{uuid.uuid4().hex}.tmp"
    try:
        handle = os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except OSError as error:
        raise OutputFolderError(f"cannot write in folder {folder}: {_reason(error)}") from None
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temp, target)
    except OSError as error:
        temp.unlink(missing_ok=True)
        raise OutputFolderError(f"cannot write {target}: {_reason(error)}") from None
    except BaseException:
        temp.unlink(missing_ok=True)
        raise
