"""The ``dreamwalker`` command: its sub-commands live in this package's modules, one group
each (``data``, ``evaluation``, ``training``, ``experiments``), all on one Typer ``app``
(``common``)."""

from __future__ import annotations

import sys

from . import data, evaluation, experiments, training  # noqa: F401 - they register the commands
from .common import app


def main() -> None:  # pragma: no cover - console entry point
    app(prog_name="dreamwalker")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
