"""Dreamwalker: mental planning for continuous vision-language navigation.

The public surface is re-exported here; everything else is reachable through its module.
"""

__version__ = "0.1.0"
