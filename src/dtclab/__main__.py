"""``python -m dtclab``: the command line."""

from .edge.cli import main

main()
