"""The user-facing edge: the ``dtclab`` command line, result directories of runs, HTML reports.

Modules: ``cli`` (the typer application), ``runner`` (``dtclab run`` / ``dtclab tune`` result
directories, staged before computing), ``report`` (``dtclab report``: one self-contained HTML page). May import every
other part; nothing imports it.
"""
