"""Pictures and pages for people: episode maps, search trees, panoramas and the episode report.

Nothing in ``world``, ``planning``, ``perception``, ``world_model`` or ``evaluation`` imports
this package; it builds on them.
"""
