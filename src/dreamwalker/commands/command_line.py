"""The command line a checkpoint's card records, read from the real argument vector."""

from __future__ import annotations

import shlex
import sys
from collections.abc import Sequence


def recorded_command(argv: Sequence[str] | None = None) -> str:
    """``argv`` (default ``sys.argv``) as one portable line: the program named ``dreamwalker``
    whatever path or launcher ran it, then every argument as given (paths unresolved),
    shell-quoted where a shell would need it."""
    argv = list(sys.argv if argv is None else argv)
    return shlex.join(["dreamwalker", *argv[1:]])


__all__ = ["recorded_command"]
