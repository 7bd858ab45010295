"""The library behind ``dreamwalker experiments`` and ``dreamwalker docs``: what each results
page runs, how its tables, findings and plots are made from finished runs, and the shared sweep
that keeps a page up to date while its runs go on. The modules under ``commands`` only parse
the command line, call one function here and print.

Layering: this package may import from ``evaluation``, ``planning``, ``training``,
``visualization``, ``data``, ``world`` and the rest of the library; none of those imports it.
"""
