"""Output folders: create them or fail with one clear line."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .errors import OutputFolderError


def ensure_output_dir(path: str | Path) -> Path:
    """Create ``path`` (and parents) and check it is writable; raise ``OutputFolderError``."""
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".write-test-"):
            pass
    except OSError as error:
        reason = error.strerror or str(error)
        raise OutputFolderError(f"cannot write to output folder {folder}: {reason}") from None
    return folder


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename, so readers never see a
    half-written file."""
    target = Path(path)
    ensure_output_dir(target.parent)
    handle, temp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.")
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
        os.replace(temp, target)
    except BaseException:
        Path(temp).unlink(missing_ok=True)
        raise
