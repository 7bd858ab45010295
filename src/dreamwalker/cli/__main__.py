"""``python -m dreamwalker.cli``: the ``dreamwalker`` command."""

from . import main

main()
